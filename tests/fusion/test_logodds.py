"""Log-odds arithmetic and increments."""

import numpy as np
import pytest

from fusion import FusionInputError, LogOddsIncrement, logit, sigmoid
from fusion.logodds import add_clamped, bounds_from_probability


def test_logit_sigmoid_round_trip_and_extremes():
    p = np.array([1e-12, 1e-4, 0.3, 0.5, 0.9, 1 - 1e-9])
    np.testing.assert_allclose(sigmoid(logit(p)), p, rtol=1e-9)
    big = sigmoid(np.array([-800.0, 800.0]))
    assert np.all(np.isfinite(big)) and big[0] == 0.0 and big[1] == 1.0


def test_bounds_stay_strictly_inside_after_float32_round_trip():
    lo, hi = bounds_from_probability(1e-6, 1 - 1e-6)
    p = sigmoid(np.array([lo, hi], dtype=np.float32))
    assert 0.0 < p[0] < p[1] < 1.0
    with pytest.raises(FusionInputError, match="p_min"):
        bounds_from_probability(0.6, 0.5)


def test_add_clamped_in_place_on_a_window():
    l = np.zeros((4, 5), np.float32)
    inc = LogOddsIncrement(0.0, 1, 2, np.array([[100.0, -100.0], [0.5, 0.0]], np.float32))
    rows, cols = inc.window
    add_clamped(l[rows, cols], inc.values, -3.0, 3.0)
    np.testing.assert_array_equal(l[1:3, 2:4], [[3.0, -3.0], [0.5, 0.0]])
    assert np.count_nonzero(l) == 3
    assert LogOddsIncrement.empty(1.0).values.size == 0
