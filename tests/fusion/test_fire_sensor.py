"""Fire-sensor likelihood (eqs. 7-13) against the brute-force per-cell reference."""

import numpy as np
import pytest

from fusion import FireSensorModel, GridGeometry, Pose, look_at, rotation_from_euler_zyx
from fusion.fire_sensor import (
    confidence,
    detection_probabilities,
    fire_sensor_increment,
    fire_sensor_log_ratio,
)
from fusion.geometry import sample_poses
from fusion.reference import fire_sensor_log_ratio_bruteforce


def hilly(shape=(60, 70)) -> GridGeometry:
    yy, xx = np.mgrid[0 : shape[0], 0 : shape[1]]
    z = 6.0 * np.exp(-((xx - 30) ** 2 + (yy - 25) ** 2) / 300.0) + 0.05 * xx
    return GridGeometry((100.0, -50.0), 1.0, z)


def full(geo, inc):
    out = np.zeros(geo.shape)
    if inc.values.size:
        out[inc.window] = inc.values
    return out


POSES = [
    # looking down from 25 m, oblique from 20 m, rolled and pitched, at the grid edge
    Pose(
        look_at(np.array([130.0, -25.0, 25.0]), np.array([130.001, -25.0, 0.0])),
        np.array([130.0, -25.0, 25.0]),
    ),
    Pose(
        look_at(np.array([110.0, -40.0, 20.0]), np.array([140.0, -10.0, 0.0])),
        np.array([110.0, -40.0, 20.0]),
    ),
    Pose(rotation_from_euler_zyx(0.4, 2.6, 0.3), np.array([150.0, -20.0, 30.0])),
    Pose(
        look_at(np.array([98.0, -52.0, 12.0]), np.array([110.0, -40.0, 0.0])),
        np.array([98.0, -52.0, 12.0]),
    ),
]


@pytest.mark.parametrize("pose_i", range(len(POSES)))
@pytest.mark.parametrize("detected", [True, False])
def test_fast_path_matches_bruteforce(pose_i, detected):
    geo = hilly()
    model = FireSensorModel(h_aperture_deg=50.0, v_aperture_deg=30.0, max_range_m=45.0)
    pose = POSES[pose_i]
    fast = full(geo, fire_sensor_increment(model, geo, [pose], detected, 0.0))
    ref = fire_sensor_log_ratio_bruteforce(model, geo, [pose], detected)
    np.testing.assert_allclose(fast, ref, rtol=1e-5, atol=1e-6)
    assert np.count_nonzero(ref) > 20
    # outside the field of view the ratio is exactly 0, also in the fast path's window
    assert np.all(fast[ref == 0.0] == 0.0)


def test_pose_sampling_eq7_matches_bruteforce_and_widens_footprint():
    geo = hilly()
    model = FireSensorModel(max_range_m=40.0)
    cov = np.diag([1.0, 1.0, 0.5, 0.03, 0.03, 0.05])
    poses = sample_poses(POSES[0], cov, 16, np.random.default_rng(3))
    fast = full(geo, fire_sensor_increment(model, geo, poses, True, 0.0))
    ref = fire_sensor_log_ratio_bruteforce(model, geo, poses, True)
    np.testing.assert_allclose(fast, ref, rtol=1e-5, atol=1e-6)
    single = fire_sensor_log_ratio_bruteforce(model, geo, [POSES[0]], True)
    assert np.count_nonzero(ref) > np.count_nonzero(single)
    # uncertainty softens the peak: the best cell is less certain than without it
    assert ref.max() < single.max()


def test_weighting_functions_meet_at_the_edge():
    """Fig. 4: P_D(x) and P_F(x) decrease with angle and range and meet at the edge."""
    model = FireSensorModel(p_d=0.95, p_f=0.05, p_edge=0.02, h_aperture_deg=40.0, max_range_m=50.0)
    angles = np.radians(np.linspace(0.0, 25.0, 26))
    pts = np.stack([10.0 * np.sin(angles), np.zeros_like(angles), 10.0 * np.cos(angles)], 1)
    p_d, p_f = detection_probabilities(model, confidence(model, pts))
    assert np.all(np.diff(p_d) <= 0) and np.all(np.diff(p_f) <= 0)
    edge = angles >= np.radians(20.0)
    np.testing.assert_allclose(p_d[edge], 0.02)
    np.testing.assert_allclose(p_f[edge], 0.02)
    assert p_d[0] > 0.9 and p_f[0] > 0.04
    ranges = np.linspace(1.0, 60.0, 60)
    p_d, _ = detection_probabilities(
        model, confidence(model, np.stack([0 * ranges, 0 * ranges, ranges], 1))
    )
    assert np.all(np.diff(p_d) <= 0) and np.all(p_d[ranges >= 50.0] == 0.02)


def test_perfect_sensor_is_finite():
    model = FireSensorModel(p_d=1.0, p_f=0.0)
    pts = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 5.0]])
    for det in (True, False):
        r = fire_sensor_log_ratio(model, pts, [Pose(np.eye(3), np.zeros(3))], det)
        assert np.all(np.isfinite(r)) and np.all(np.abs(r) < 8.0)


@pytest.mark.parametrize("aperture", [40.0, 120.0, 170.0])
def test_wide_tilted_sensor_matches_bruteforce(aperture):
    """Range-clipped views (the sensor tilted towards the horizon) miss no cell."""
    geo = GridGeometry.flat((0.0, 0.0), 2.0, (100, 100))
    model = FireSensorModel(h_aperture_deg=aperture, v_aperture_deg=aperture, max_range_m=90.0)
    pos = np.array([100.0, 100.0, 10.0])
    pose = Pose(look_at(pos, np.array([200.0, 60.0, 0.0])), pos)
    fast = full(geo, fire_sensor_increment(model, geo, [pose], True, 0.0))
    ref = fire_sensor_log_ratio_bruteforce(model, geo, [pose], True)
    assert np.count_nonzero(ref) > 100
    np.testing.assert_allclose(fast, ref, rtol=1e-5, atol=1e-6)
