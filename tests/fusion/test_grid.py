"""FireGrid: bounds, Bayes invariants, time, increments, persistence, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fusion import (
    CameraReading,
    CameraSensorModel,
    FireGrid,
    FireSensorModel,
    FireSensorReading,
    FusionInputError,
    GridConfig,
    GridFileError,
    GridGeometry,
    LogOddsIncrement,
    PinholeCamera,
    Pose,
    SpreadModel,
    look_at,
)
from fusion.reference import fire_sensor_log_ratio_bruteforce


def small_grid(spread=None, **cfg) -> FireGrid:
    z = np.add.outer(np.linspace(0, 3, 40), np.linspace(0, 2, 50))
    geo = GridGeometry((-10.0, 5.0), 1.0, z)
    return FireGrid(geo, GridConfig(**cfg), spread)


def down_pose(x, y, alt) -> Pose:
    pos = np.array([x, y, alt])
    return Pose(look_at(pos, np.array([x + 1e-3, y, 0.0])), pos)


def reading(t, detected, x=5.0, y=25.0, alt=15.0, **model) -> FireSensorReading:
    return FireSensorReading(t, detected, down_pose(x, y, alt), FireSensorModel(**model))


_CAM = PinholeCamera.from_fov(40, 30, 60.0)
_CAM_COV = np.diag([0.3] * 3 + [1e-4] * 3)


def camera_reading(t, x, y, p_d, p_f, seed):
    pos = np.array([x, y, 20.0])
    pose = Pose(look_at(pos, np.array([15.0, 25.0, 1.0])), pos)
    img = np.random.default_rng(seed).random((30, 40)) < 0.3
    return CameraReading(t, img, _CAM, pose, _CAM_COV, CameraSensorModel(p_d=p_d, p_f=p_f))


_update = st.tuples(
    st.sampled_from(["fire", "inc", "predict", "camera"]),
    st.floats(-12, 42),
    st.floats(8, 45),
    st.booleans(),
    st.floats(-1e6, 1e6, allow_nan=False),
    st.floats(0.0, 30.0),
)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.lists(_update, min_size=1, max_size=25), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_probabilities_stay_in_open_interval(updates, p_d, p_f):
    grid = small_grid(SpreadModel(rate_of_spread_mps=0.5, wind_speed_mps=3.0, slope_aware=True))
    t = 0.0
    for kind, x, y, det, big, dt in updates:
        t += dt
        if kind == "fire":
            grid.apply(reading(t, det, x=x, y=y, p_d=p_d, p_f=p_f, max_range_m=60.0))
        elif kind == "camera":
            grid.apply(camera_reading(t, x, y - 20.0, p_d, p_f, int(abs(big)) % 1000))
        elif kind == "inc":
            vals = np.full((5, 7), big, dtype=np.float32)
            grid.apply_increment(LogOddsIncrement(t, 3, 4, vals))
        else:
            grid.predict_to(t)
        p = grid.probability()
        assert np.all(np.isfinite(grid.logodds))
        assert np.all(p > 0.0) and np.all(p < 1.0)


def test_equal_pd_pf_changes_nothing():
    grid = small_grid()
    grid.apply(reading(0.0, True, p_d=0.2, p_f=0.4))  # make the state non-uniform
    before = grid.logodds.copy()
    for det in (True, False):
        grid.apply(reading(0.1, det, p_d=0.3, p_f=0.3))
    assert np.array_equal(grid.logodds, before)


def test_updates_commute():
    a, b = small_grid(), small_grid()
    r1, r2 = reading(0.0, True, x=3.0), reading(0.0, False, x=8.0, y=22.0)
    a.apply(r1)
    a.apply(r2)
    b.apply(r2)
    b.apply(r1)
    np.testing.assert_allclose(a.logodds, b.logodds, atol=1e-6)
    assert not np.allclose(a.logodds, small_grid().logodds)


@pytest.mark.parametrize("detected", [True, False])
def test_detection_raises_miss_lowers_outside_bit_identical(detected):
    grid = small_grid()
    grid.apply(reading(0.0, True, x=20.0, y=30.0, p_d=0.6, p_f=0.2))  # non-uniform background
    before = grid.logodds.copy()
    r = reading(1.0, detected)
    grid.apply(r)
    ref = fire_sensor_log_ratio_bruteforce(r.model, grid.geometry, [r.pose], detected)
    in_view = ref != 0.0
    assert in_view.sum() > 50
    diff = grid.logodds.astype(np.float64) - before
    if detected:
        assert np.all(diff[in_view] > 0)
    else:
        assert np.all(diff[in_view] < 0)
    assert np.array_equal(grid.logodds[~in_view], before[~in_view])


def test_apply_all_is_eq6_sum():
    a, b = small_grid(), small_grid()
    rs = [reading(2.0, True), reading(2.0, False, x=9.0)]
    a.apply_all(rs)
    for r in rs:
        b.apply(r)
    np.testing.assert_allclose(a.logodds, b.logodds, atol=1e-6)
    assert a.time_s == 2.0


def test_increment_can_be_sent_to_another_grid():
    a, b = small_grid(), small_grid()
    inc = a.apply(reading(0.0, True))
    b.apply_increment(inc)
    assert np.array_equal(a.logodds, b.logodds)


def test_grid_predicts_to_reading_time_and_tolerates_small_lateness():
    grid = small_grid(SpreadModel(rate_of_spread_mps=0.2), time_tolerance_s=0.5)
    grid.apply(reading(10.0, True))
    assert grid.time_s == 10.0
    grid.apply(reading(9.7, True))  # within tolerance: applied at the grid's time
    assert grid.time_s == 10.0
    before = grid.logodds.copy()
    with pytest.raises(FusionInputError, match="time_s"):
        grid.apply(reading(9.0, True))
    assert np.array_equal(grid.logodds, before) and grid.time_s == 10.0


def test_prior_and_bounds():
    grid = small_grid(prior=0.2, p_min=0.01, p_max=0.9)
    np.testing.assert_allclose(grid.probability(), 0.2, rtol=1e-6)
    for _ in range(30):
        grid.apply(reading(0.0, True, p_d=0.99, p_f=0.01))
    assert grid.probability().max() == pytest.approx(0.9, rel=1e-5)
    with pytest.raises(FusionInputError, match="prior"):
        GridConfig(prior=0.5, p_max=0.4)
    with pytest.raises(FusionInputError, match="p_min"):
        GridConfig(p_min=0.0)


def test_save_load_lossless(tmp_path):
    grid = small_grid(SpreadModel(rate_of_spread_mps=0.1, wind_speed_mps=2.0, slope_aware=True))
    grid.apply(reading(3.5, True))
    path = tmp_path / "g.npz"
    grid.save(path)
    assert [p.name for p in tmp_path.iterdir()] == ["g.npz"]
    back = FireGrid.load(path)
    assert np.array_equal(back.logodds, grid.logodds) and back.logodds.dtype == grid.logodds.dtype
    assert back.time_s == grid.time_s and back.config == grid.config and back.spread == grid.spread
    assert back.geometry.origin_m == grid.geometry.origin_m
    assert np.array_equal(back.geometry.elevation_m, grid.geometry.elevation_m)
    # both evolve identically afterwards
    for g in (grid, back):
        g.apply(reading(9.0, False, x=0.0))
    assert np.array_equal(back.logodds, grid.logodds)


def test_load_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a grid")
    with pytest.raises(GridFileError, match=r"bad\.npz"):
        FireGrid.load(bad)
    np.savez(tmp_path / "partial.npz", logodds=np.zeros((2, 2), np.float32))
    with pytest.raises(GridFileError, match="missing field"):
        FireGrid.load(tmp_path / "partial.npz")


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Pose(np.eye(3) * np.nan, np.zeros(3)), "pose.rotation"),
        (lambda: Pose(np.eye(3), np.array([0.0, np.inf, 0.0])), "pose.position_m"),
        (lambda: Pose(np.eye(3) * 2.0, np.zeros(3)), "proper rotation"),
        (lambda: Pose(np.eye(3), np.zeros(2)), "shape"),
        (lambda: FireSensorModel(p_d=1.2), "p_d"),
        (lambda: FireSensorModel(p_f=-0.1), "p_f"),
        (lambda: FireSensorModel(h_aperture_deg=0.0), "h_aperture_deg"),
        (
            lambda: FireSensorReading(
                0.0, True, down_pose(0, 0, 10), pose_covariance=-np.eye(6), pose_samples=5
            ),
            "positive semi-definite",
        ),
        (
            lambda: FireSensorReading(
                0.0, True, down_pose(0, 0, 10), pose_covariance=np.triu(np.ones((6, 6)))
            ),
            "not symmetric",
        ),
    ],
)
def test_bad_input_names_the_field(make, match):
    with pytest.raises(FusionInputError, match=match):
        make()


def test_bad_reading_leaves_grid_unchanged():
    grid = small_grid(SpreadModel())
    grid.apply(reading(1.0, True))
    before, t = grid.logodds.copy(), grid.time_s
    bad = FireSensorReading(
        5.0, True, down_pose(0, 0, 10), pose_covariance=np.eye(6), pose_samples=3
    )
    with pytest.raises(FusionInputError, match="rng"):
        grid.apply_all([reading(5.0, True), bad])  # the valid one must not be applied either
    with pytest.raises(FusionInputError, match="time_s"):
        grid.apply(reading(float("nan"), True))
    assert np.array_equal(grid.logodds, before) and grid.time_s == t


def test_grid_from_dem_samples_a_plane_exactly():
    yy, xx = np.mgrid[0:30, 0:40].astype(float)
    dem = 3.0 + 0.2 * (5.0 * xx + 2.5) - 0.1 * (5.0 * yy + 2.5)  # 5 m DEM over a plane
    geo = GridGeometry.from_dem(
        dem, (0.0, 0.0), 5.0, origin_m=(20.0, 30.0), resolution_m=1.0, shape=(50, 60)
    )
    xy = geo.cell_xy()
    np.testing.assert_allclose(
        geo.elevation_m, 3.0 + 0.2 * xy[..., 0] - 0.1 * xy[..., 1], atol=1e-9
    )
    gx, gy = geo.elevation_gradient
    np.testing.assert_allclose(gx, 0.2, atol=1e-9)
    np.testing.assert_allclose(gy, -0.1, atol=1e-9)
    assert geo.cell_of(np.array([20.2, 30.9])).tolist() == [0, 0]
    assert geo.window_from_xy_bounds(1000.0, 1001.0, 0.0, 1.0) is None


def test_geometry_rejects_bad_values():
    with pytest.raises(FusionInputError, match="resolution_m"):
        GridGeometry((0.0, 0.0), 0.0, np.zeros((3, 3)))
    with pytest.raises(FusionInputError, match="elevation_m"):
        GridGeometry((0.0, 0.0), 1.0, np.array([[0.0, np.nan]]))
    with pytest.raises(FusionInputError, match="origin_m"):
        GridGeometry((0.0,), 1.0, np.zeros((3, 3)))


def test_apply_all_predicts_to_each_reading_in_time_order():
    a, b = (
        small_grid(SpreadModel(rate_of_spread_mps=0.5)),
        small_grid(SpreadModel(rate_of_spread_mps=0.5)),
    )
    early, late = reading(1.0, True), reading(50.0, True, x=20.0)
    a.apply_all([late, early])
    b.apply(early)
    b.apply(late)
    np.testing.assert_allclose(a.logodds, b.logodds, atol=1e-6)


def test_huge_finite_increment_saturates_without_inf():
    grid = small_grid()
    grid.apply_increment(LogOddsIncrement(0.0, 0, 0, np.full((3, 3), 1e300)))
    assert np.all(np.isfinite(grid.logodds))
    assert grid.probability()[0, 0] == pytest.approx(1 - 1e-4, rel=1e-4)


def test_non_numeric_time_and_sample_count_name_the_field():
    grid = small_grid()
    with pytest.raises(FusionInputError, match="time_s"):
        grid.apply(reading("abc", True))
    with pytest.raises(FusionInputError, match="pose_samples"):
        FireSensorReading(
            0.0, True, down_pose(0, 0, 10), pose_covariance=np.eye(6), pose_samples=2.5
        )


def _flat_increment(t, value, shape=(40, 50)):
    return LogOddsIncrement(t, 0, 0, np.full(shape, value, np.float32))


def test_same_instant_readings_are_one_sum_then_clamped_whatever_their_order():
    hi = small_grid().bounds[1]
    ends = []
    for order in ((3.0, -3.0), (-3.0, 3.0)):
        g = small_grid()
        g.logodds[...] = hi  # saturated
        for v in order:
            g.apply_increment(_flat_increment(1.0, v))
        ends.append(g.logodds.copy())
    np.testing.assert_array_equal(ends[0], ends[1])
    np.testing.assert_allclose(ends[0], hi)  # eq. (6): +3 - 3 = 0 at one instant


def test_readings_at_different_instants_clamp_in_turn():
    g = small_grid()
    hi = g.bounds[1]
    g.logodds[...] = hi
    g.apply_increment(_flat_increment(1.0, 3.0))  # clamped at the first instant
    g.apply_increment(_flat_increment(2.0, -3.0))  # a later instant starts from the clamp
    np.testing.assert_allclose(g.logodds, np.float32(hi - 3.0), atol=1e-5)


def test_same_instant_sum_notices_outside_changes():
    g = small_grid()
    g.apply_increment(_flat_increment(1.0, 2.0))
    g.logodds[...] = 0.0  # changed by hand between two readings of one instant
    g.apply_increment(_flat_increment(1.0, 1.0))
    np.testing.assert_allclose(g.logodds, 1.0)


def test_a_long_gap_is_bounded_and_an_absurd_one_is_an_error():
    g = small_grid(spread=SpreadModel(rate_of_spread_mps=0.1))
    g.logodds[20, 20] = g.bounds[1]
    g.predict_to(86400.0)  # one day: beyond the crossing time, the closed-form limit
    assert np.all(g.logodds == g.bounds[1])
    with pytest.raises(FusionInputError, match="max_gap_s"):
        g.apply(reading(1.7e9, True))
    assert g.time_s == 86400.0


def test_late_readings_join_the_instant_they_are_applied_at():
    """5.0, then 4.8 (late, within the tolerance), then 5.0: one instant, one clamp."""
    ends = []
    for order in ((5.0, 3.0), (4.8, -3.0), (5.0, 0.0)), ((5.0, 0.0), (4.8, -3.0), (5.0, 3.0)):
        g = small_grid()
        g.predict_to(5.0)
        g.logodds[...] = g.bounds[1]
        for t, v in order:
            g.apply_increment(_flat_increment(t, v))
        ends.append(g.logodds.copy())
    np.testing.assert_array_equal(ends[0], ends[1])
    np.testing.assert_allclose(ends[0], np.float32(small_grid().bounds[1]))
