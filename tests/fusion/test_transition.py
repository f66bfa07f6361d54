"""Prediction (eq. 5): spread kernels, identities and the no-disappearance property."""

import numpy as np
import pytest

from fusion import FireGrid, GridGeometry, SpreadModel, logit, neighbour_rates, predict
from fusion.logodds import bounds_from_probability

BOUNDS = bounds_from_probability(1e-4, 1 - 1e-4)


def grid_with_fire(spread, z=None, shape=(41, 41)):
    z = np.zeros(shape) if z is None else z
    g = FireGrid(GridGeometry((0.0, 0.0), 1.0, z), spread=spread)
    g.logodds[20, 20] = np.float32(logit(0.99))
    return g


def test_dt_zero_is_identity():
    g = grid_with_fire(SpreadModel(rate_of_spread_mps=0.5, wind_speed_mps=4.0, slope_aware=True))
    g.logodds[3:9, 5:7] = 1.3
    before = g.logodds.copy()
    g.predict_to(0.0)
    predict(g.logodds, neighbour_rates(SpreadModel(), 1.0), 0.0, BOUNDS)
    assert np.array_equal(g.logodds, before)


def test_fire_does_not_disappear_and_background_is_invariant():
    g = grid_with_fire(SpreadModel(rate_of_spread_mps=0.2))
    before = g.logodds.copy()
    g.predict_to(20.0)  # about 4 m of spread
    assert np.all(g.logodds >= before)  # prediction never lowers a cell
    assert g.logodds[20, 20] == before[20, 20]  # the fire keeps its probability
    assert g.logodds[20, 25] > before[20, 25]  # and spreads
    assert np.array_equal(g.logodds[0, :5], before[0, :5])  # far background untouched
    p = g.probability()
    assert np.all(p > 0) and np.all(p < 1)


def test_isotropic_spread_is_symmetric():
    g = grid_with_fire(SpreadModel(rate_of_spread_mps=0.3))
    g.predict_to(20.0)
    l = g.logodds
    np.testing.assert_allclose(l, l[::-1, :], atol=1e-6)
    np.testing.assert_allclose(l, l[:, ::-1], atol=1e-6)
    np.testing.assert_allclose(l, l.T, atol=1e-6)


def _extent(p, axis_slice):
    return float(np.sum(p[axis_slice] - p.min()))


def test_wind_spreads_downwind():
    # wind from the west blows to the east (+x, increasing column)
    g = grid_with_fire(SpreadModel(rate_of_spread_mps=0.2, wind_speed_mps=6.0, wind_from_deg=270.0))
    g.predict_to(30.0)
    p = g.probability()
    east, west = _extent(p, (20, slice(21, 41))), _extent(p, (20, slice(0, 20)))
    north, south = _extent(p, (slice(21, 41), 20)), _extent(p, (slice(0, 20), 20))
    assert east > 3.0 * west
    assert north == pytest.approx(south, rel=1e-4)


def test_slope_spreads_uphill():
    z = np.tile(np.arange(41) * 0.5, (41, 1))  # rising to the east, ~26.6 degrees
    g = grid_with_fire(SpreadModel(rate_of_spread_mps=0.2, slope_aware=True), z=z)
    g.predict_to(30.0)
    p = g.probability()
    assert _extent(p, (20, slice(21, 41))) > 3.0 * _extent(p, (20, slice(0, 20)))


def test_uniform_fast_path_equals_general_path():
    model = SpreadModel(rate_of_spread_mps=0.3, wind_speed_mps=3.0, wind_from_deg=40.0)
    rates = neighbour_rates(model, 1.0)
    rng = np.random.default_rng(0)
    l0 = rng.normal(-3, 2, size=(30, 33)).astype(np.float32)
    a, b = l0.copy(), l0.copy()
    predict(a, rates, 2.5, BOUNDS)
    predict(b, np.broadcast_to(rates, (8, 30, 33)).copy(), 2.5, BOUNDS)
    np.testing.assert_allclose(a, b, atol=2e-5)


def test_time_slicing_is_consistent():
    model = SpreadModel(rate_of_spread_mps=0.05)
    a, b = grid_with_fire(model), grid_with_fire(model)
    a.predict_to(4.0)
    for t in np.arange(0.5, 4.01, 0.5):
        b.predict_to(float(t))
    pa, pb = a.probability(), b.probability()
    assert np.max(np.abs(pa - pb)) < 0.02
