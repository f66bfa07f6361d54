"""The simulated network: loss at its rate, delay, reordering, nothing corrupted or duplicated."""

import math
from statistics import NormalDist

import numpy as np

from scenarios.mission import Network

_Z999 = NormalDist().inv_cdf(0.9995)


def test_loss_rate_within_the_binomial_band_and_order_by_time_stamp():
    rng = np.random.default_rng(5)
    net = Network(latency_s=0.3, jitter_s=0.1, loss=0.2, rng=rng)
    n = 5000
    got = []
    for i in range(n):
        t = 0.05 * i
        net.send(t, i)
        got += net.receive(t)
    got += net.flush()
    assert net.sent == n and net.lost + len(got) == n and net.delivered == len(got)
    tol = _Z999 * math.sqrt(0.2 * 0.8 / n)
    assert abs(net.lost / n - 0.2) <= tol
    assert len(set(got)) == len(got)  # no duplicates
    # jitter (0.1 s) exceeds the send interval, yet the reorder window gives time-stamp order
    assert got == sorted(got)


def test_no_message_is_released_before_its_window():
    net = Network(latency_s=0.5, jitter_s=0.0, loss=0.0, rng=np.random.default_rng(0))
    net.send(1.0, "a")
    assert net.receive(1.49) == []
    assert net.receive(1.5) == ["a"]
    assert net.flush() == []
