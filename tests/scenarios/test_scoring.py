"""Scoring: the grid scores against reference computations, rates, expectations."""

import itertools
import math

import numpy as np
import pytest

from scenarios import scoring
from scenarios.scoring import (
    auroc,
    brier_score,
    check_expectations,
    expected_calibration_error,
    grid_scores,
    log_loss,
    sensor_rates,
)


def test_auroc_is_the_pairwise_probability_with_ties_counted_half():
    rng = np.random.default_rng(0)
    for _ in range(20):
        n = int(rng.integers(5, 40))
        p = np.round(rng.random(n), 1)  # many ties
        y = rng.random(n) < 0.4
        if y.all() or not y.any():
            continue
        pos, neg = p[y], p[~y]
        ref = np.mean(
            [1.0 if a > b else 0.5 if a == b else 0.0 for a, b in itertools.product(pos, neg)]
        )
        assert auroc(p, y) == pytest.approx(ref, abs=1e-12)
    assert auroc(np.ones(4), np.zeros(4, bool)) is None
    assert auroc(np.array([0.1, 0.9]), np.array([False, True])) == 1.0


def test_brier_log_loss_and_ece_on_analytic_cases():
    p = np.array([0.2, 0.2, 0.8, 0.8])
    y = np.array([0, 1, 1, 1], bool)
    assert brier_score(p, y) == pytest.approx((0.04 + 0.64 + 0.04 + 0.04) / 4)
    assert log_loss(p, y) == pytest.approx(-(math.log(0.8) + math.log(0.2) + 2 * math.log(0.8)) / 4)
    # bins: 0.2 -> mean y 0.5 (gap 0.3), 0.8 -> mean y 1.0 (gap 0.2): ECE = 0.5*0.3 + 0.5*0.2
    assert expected_calibration_error(p, y) == pytest.approx(0.25)
    # a calibrated forecaster's ECE shrinks with the sample (binomial noise only)
    rng = np.random.default_rng(1)
    q = rng.random(200_000)
    assert expected_calibration_error(q, rng.random(q.size) < q) < 0.01
    g = grid_scores(np.full((3, 3), 0.5), np.eye(3))
    assert g["burning_cells"] == 3 and g["auroc"] == 0.5 and g["brier"] == 0.25


def test_sensor_rates_and_expectations():
    r = sensor_rates(
        [(0, True, True), (1, True, False), (2, False, True), (3, False, False), (4, False, False)]
    )
    assert r == {"p_d": 0.5, "p_f": pytest.approx(1 / 3), "n_fire": 2, "n_clear": 3}
    assert sensor_rates([(0, False, False)])["p_d"] is None
    m = {"detection": {"final_error_m": 2.5, "time_to_confirm_s": None}, "alarms_raised": 3}
    assert check_expectations(m, {"detection.final_error_m": (0, 3)}) == []
    fails = check_expectations(
        m, {"alarms_raised": (2, 2), "detection.time_to_confirm_s": (None, 60), "grid.x": (0, 1)}
    )
    assert fails == [
        "alarms_raised = 3, expected in [2, 2]",
        "detection.time_to_confirm_s: null (not measured in this run), expected in [None, 60]",
        "grid.x: no such metric",
    ]


def test_an_alarm_on_a_wide_front_is_that_fires_however_far_from_its_centre():
    """A burning ring of radius 30 m: its centre lies in the burnt-out middle."""
    ang = np.linspace(0.0, 2.0 * np.pi, 400, endpoint=False)
    ring = np.stack([200.0 + 30.0 * np.cos(ang), 200.0 + 30.0 * np.sin(ang)], -1)
    front = scoring.FRONT_MATCH_RADIUS_M
    truth = [(0.0, {"a": np.array([200.0, 200.0, 0.0])}), (10.0, {"a": None})]
    cells = [(0.0, {"a": ring.astype(np.float32)}), (10.0, {"a": np.zeros((0, 2), np.float32)})]
    on_front = np.array([229.0, 203.0])  # 29 m from the centre, on the ring
    assert scoring.match_fire(truth, cells, 5.0, on_front) == "a"
    assert scoring.match_fire(truth, None, 5.0, on_front) is None  # by centre alone: false
    assert scoring.match_fire(truth, [], 5.0, on_front) is None
    assert scoring.match_fire(truth, cells, 5.0, np.array([230.0 + front + 0.5, 200.0])) is None
    assert scoring.match_fire(truth, cells, 5.0, np.array([230.0 + front - 0.5, 200.0])) == "a"
    assert scoring.match_fire(truth, cells, 10.0, on_front) is None  # the fire is out by then
    # the nearest of two fires wins, by their footprints
    two = [(0.0, {"a": np.array([200.0, 200.0, 0.0]), "b": np.array([244.0, 200.0, 0.0])})]
    two_cells = [(0.0, {"a": ring, "b": np.array([[244.0, 200.0]])})]
    assert scoring.match_fire(two, two_cells, 0.0, np.array([233.0, 200.0])) == "a"
    assert scoring.match_fire(two, two_cells, 0.0, np.array([240.0, 200.0])) == "b"


def test_a_compact_fire_is_matched_by_its_centre_alone():
    """A 6 m disc: the footprint rule adds nothing (a rock 15.8 m off stays a false alarm)."""
    g = np.arange(-2.5, 3.0)
    disc = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    disc = disc[np.hypot(*disc.T) <= 3.0] + 100.0
    truth = [(0.0, {"pile": np.array([100.0, 100.0, 0.0])})]
    cells = [(0.0, {"pile": disc})]
    for r in np.linspace(0.05, 29.95, 300):  # off the exact boundary (rounding)
        for a in np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False):
            xy = np.array([100.0 + r * np.cos(a), 100.0 + r * np.sin(a)])
            expected = "pile" if r <= scoring.MATCH_RADIUS_M else None
            assert scoring.match_fire(truth, cells, 0.0, xy) == expected, (r, a)
