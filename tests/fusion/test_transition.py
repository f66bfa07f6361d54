"""Prediction (eq. 5): a front that moves at its rate, wind and slope factors, invariants."""

import math

import numpy as np
import pytest

from fusion import (
    FireGrid,
    FusionInputError,
    GridGeometry,
    SpreadModel,
    logit,
    neighbour_rates,
    predict,
)
from fusion.logodds import bounds_from_probability
from fusion.transition import crossing_time_s

BOUNDS = bounds_from_probability(1e-4, 1 - 1e-4)
DIRECTIONS = [(0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1)]  # (dr, dc)


def grid_with_fire(spread, z=None, shape=(41, 41), centre=None):
    z = np.zeros(shape) if z is None else z
    g = FireGrid(GridGeometry((0.0, 0.0), 1.0, z), spread=spread)
    r, c = centre or (shape[0] // 2, shape[1] // 2)
    g.logodds[r, c] = g.bounds[1]  # a certain fire (p at its clamp)
    return g


def front_distance_m(p, centre, direction, res=1.0, threshold=0.5):
    """Distance from ``centre`` along a neighbour direction to the p = threshold crossing.

    Linear interpolation between the last cell over the threshold and the first under it,
    written independently of the module under test.
    """
    dr, dc = direction
    r, c = centre
    values = []
    while 0 <= r < p.shape[0] and 0 <= c < p.shape[1]:
        values.append(float(p[r, c]))
        r, c = r + dr, c + dc
    k = next(i for i, v in enumerate(values) if v <= threshold)
    frac = (values[k - 1] - threshold) / (values[k - 1] - values[k])
    return (k - 1 + frac) * res * math.hypot(dr, dc)


def test_dt_zero_is_identity():
    g = grid_with_fire(SpreadModel(rate_of_spread_mps=0.5, wind_speed_mps=4.0, slope_aware=True))
    g.logodds[3:9, 5:7] = 1.3
    before = g.logodds.copy()
    g.predict_to(0.0)
    predict(g.logodds, neighbour_rates(SpreadModel(), 1.0), 0.0, BOUNDS)
    assert np.array_equal(g.logodds, before)


def test_fire_never_lowers_and_background_is_bit_identical():
    g = grid_with_fire(SpreadModel(rate_of_spread_mps=0.2))
    before = g.logodds.copy()
    g.predict_to(20.0)  # 4 m of spread
    assert np.all(g.logodds >= before)  # prediction never lowers a cell
    assert g.logodds[20, 20] == before[20, 20]  # the fire keeps its probability
    assert g.logodds[20, 23] > before[20, 23]  # and spreads
    assert np.array_equal(g.logodds[0, :10], before[0, :10])  # beyond reach: untouched
    p = g.probability()
    assert np.all(p > 0) and np.all(p < 1)


def test_uniform_background_does_not_drift_over_a_long_mission():
    g = FireGrid(GridGeometry.flat((0.0, 0.0), 1.0, (30, 30)), spread=SpreadModel(0.1))
    before = g.logodds.copy()
    for t in np.arange(1.0, 1801.0, 1.0):  # 30 minutes in 1 s steps
        g.predict_to(float(t))
    assert np.array_equal(g.logodds, before)


def test_prediction_alone_raises_no_alarm():
    # a noisy background under the alarm threshold: its bumps widen, they never grow taller
    rng = np.random.default_rng(3)
    l0 = np.float32(logit(np.clip(rng.uniform(0.002, 0.45, (60, 60)), 0, 1)))
    g = FireGrid(GridGeometry.flat((0.0, 0.0), 1.0, (60, 60)), spread=SpreadModel(0.1), logodds=l0)
    g.predict_to(1800.0)
    p = g.probability()
    assert p.max() <= float(1 / (1 + np.exp(-l0.max()))) + 1e-6
    assert p.max() < 0.5


@pytest.mark.parametrize("dt_s", [0.1, 1.0, 5.0])
def test_front_advances_at_r0_in_eight_directions(dt_s):
    r0 = 0.1
    g = grid_with_fire(SpreadModel(rate_of_spread_mps=r0), shape=(101, 101))
    fronts = {}
    for t_end in (100.0, 350.0):
        for t in np.arange(g.time_s + dt_s, t_end + 1e-9, dt_s):
            g.predict_to(float(t))
        p = g.probability()
        fronts[t_end] = [front_distance_m(p, (50, 50), d) for d in DIRECTIONS]
    for k, d in enumerate(DIRECTIONS):
        speed = (fronts[350.0][k] - fronts[100.0][k]) / 250.0
        assert speed / r0 == pytest.approx(1.0, abs=0.10), (d, speed)
        # and the front's position itself is R0 t (within the cell it starts from)
        assert fronts[350.0][k] == pytest.approx(r0 * 350.0, rel=0.05), d


def test_downwind_upwind_and_crosswind_speeds_follow_the_wind_factor():
    model = SpreadModel(rate_of_spread_mps=0.1, wind_speed_mps=4.0, wind_from_deg=270.0)
    g = grid_with_fire(model, shape=(91, 181), centre=(45, 90))  # wind blows to +x (east)
    fronts = {}
    for t in (100.0, 300.0):
        g.predict_to(t)
        p = g.probability()
        fronts[t] = {d: front_distance_m(p, (45, 90), d) for d in [(0, 1), (0, -1), (1, 0)]}
    speed = {d: (fronts[300.0][d] - fronts[100.0][d]) / 200.0 for d in fronts[300.0]}
    c_u = model.wind_coefficient_s_per_m * model.wind_speed_mps
    assert speed[(0, 1)] / speed[(0, -1)] == pytest.approx(math.exp(2 * c_u), rel=0.10)
    assert speed[(0, 1)] == pytest.approx(model.front_speed_mps(90.0), rel=0.10)
    assert speed[(0, -1)] == pytest.approx(model.front_speed_mps(270.0), rel=0.10)
    assert speed[(1, 0)] == pytest.approx(model.front_speed_mps(0.0), rel=0.10)  # crosswind: R0


def test_upslope_speed_follows_mcarthur_over_the_ground():
    theta = 15.0
    x = np.arange(161) * 1.0
    z = np.tile(x * math.tan(math.radians(theta)), (41, 1))  # rising to the east
    model = SpreadModel(rate_of_spread_mps=0.1, slope_aware=True)
    up = grid_with_fire(model, z=z, shape=z.shape, centre=(20, 80))
    flat = grid_with_fire(model, shape=z.shape, centre=(20, 80))
    speed = {}
    for name, g in (("up", up), ("flat", flat)):
        f = {}
        for t in (60.0, 200.0):
            g.predict_to(t)
            f[t] = front_distance_m(g.probability(), (20, 80), (0, 1))
        speed[name] = (
            (f[200.0] - f[60.0]) / 140.0 / (math.cos(math.radians(theta)) if name == "up" else 1.0)
        )
    assert speed["up"] / speed["flat"] == pytest.approx(2.0 ** (theta / 10.0), rel=0.10)
    assert speed["up"] == pytest.approx(model.front_speed_mps(90.0, slope_deg=theta), rel=0.10)


def _reference_step(p, a):
    """One sub-step of eq. (5)'s upwind form, cell by cell with scalar maths."""
    ny, nx = p.shape
    out = p.copy()
    offsets = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]
    for r in range(ny):
        for c in range(nx):
            best = 0.0
            for k, (dr, dc) in enumerate(offsets):
                rr = min(max(r + dr, 0), ny - 1)  # the edge cell continues beyond the grid
                cc = min(max(c + dc, 0), nx - 1)
                ak = a[k] if np.ndim(a[k]) == 0 else a[k][r, c]
                best = max(best, ak * (p[rr, cc] - p[r, c]))
            out[r, c] = p[r, c] + best
    return out


@pytest.mark.parametrize("slope", [False, True])
def test_predict_matches_a_separately_written_step(slope):
    rng = np.random.default_rng(0)
    z = rng.normal(0.0, 0.15, (12, 14)).cumsum(axis=1)
    model = SpreadModel(rate_of_spread_mps=0.3, wind_speed_mps=3.0, wind_from_deg=40.0)
    if slope:
        model = SpreadModel(0.3, 3.0, 40.0, slope_aware=True)
    rates = neighbour_rates(model, 1.0, z)
    p0 = rng.uniform(0.001, 0.999, z.shape)
    l = np.float32(logit(p0))
    dt = 0.24 / float(np.max(rates))  # one sub-step: max rate * dt <= 1/4
    predict(l, rates, dt, BOUNDS)
    a = [rates[k, 0, 0] * dt if rates.shape[1:] == (1, 1) else rates[k] * dt for k in range(8)]
    ref = _reference_step(1 / (1 + np.exp(-np.float64(np.float32(logit(p0))))), a)
    np.testing.assert_allclose(1 / (1 + np.exp(-l.astype(np.float64))), ref, atol=2e-6)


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
    a.predict_to(40.0)
    for t in np.arange(0.5, 40.01, 0.5):
        b.predict_to(float(t))
    front_a = front_distance_m(a.probability(), (20, 20), (0, 1))
    front_b = front_distance_m(b.probability(), (20, 20), (0, 1))
    assert front_a == pytest.approx(front_b, abs=0.15)


def test_long_gap_takes_the_closed_form_limit():
    model = SpreadModel(rate_of_spread_mps=0.1)
    g = grid_with_fire(model)
    g.logodds[2, 3] = np.float32(logit(0.3))
    rates = neighbour_rates(model, 1.0)
    t_cross = crossing_time_s(rates, g.geometry.shape)
    assert t_cross == pytest.approx(41 / (0.1 / math.sqrt(2)))
    g.predict_to(3 * 86400.0)  # three days: the reach covers the grid
    assert np.all(g.logodds == g.bounds[1])


def test_absurd_time_stamp_is_a_clear_error_not_a_hang():
    g = grid_with_fire(SpreadModel(rate_of_spread_mps=0.1))
    before = g.logodds.copy()
    with pytest.raises(FusionInputError, match=r"max_gap_s.*epoch"):
        g.predict_to(1.7e9)  # epoch seconds on a grid whose clock starts at 0
    assert np.array_equal(g.logodds, before) and g.time_s == 0.0


def test_long_gap_below_the_limit_is_bounded_work():
    model = SpreadModel(rate_of_spread_mps=0.1)
    g = grid_with_fire(model, shape=(201, 201))
    t = 0.9 * crossing_time_s(neighbour_rates(model, 1.0), (201, 201))
    g.predict_to(t)  # ~2600 s in at most max(shape) * ratio sub-steps
    assert g.probability()[100, 200] > 0.5  # the front has crossed the half-width on the axis


def test_no_cell_rises_above_its_neighbourhood_even_near_the_clamp():
    g = FireGrid(GridGeometry.flat((0.0, 0.0), 1.0, (30, 30)), spread=SpreadModel(0.3))
    rng = np.random.default_rng(2)
    g.logodds[...] = np.float32(rng.uniform(7.5, 9.0, g.geometry.shape))
    top = float(g.logodds.max())
    for t in np.arange(1.0, 601.0, 1.0):
        g.predict_to(float(t))
    assert float(g.logodds.max()) <= top  # no upward ratchet from float32 round trips
