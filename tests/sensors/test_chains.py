"""The camera chains (sensors.chains): one interface for both cameras, the world's truth,
depth at the image's resolution, the two visual renderings, seeded determinism."""

import numpy as np
import pytest

from scenes import (
    CameraIntrinsics,
    ClutterConfig,
    FireConfig,
    PayloadConfig,
    Terrain,
    VehicleConfig,
    WorldConfig,
    build_world,
)
from scenes.landcover import LandCover
from sensors.chains import InfraredChain, VisualChain, make_camera_chain
from sensors.errors import SensorError
from sensors.infrared import supersampled_intrinsics
from sensors.truth import BURNING_K

_N = 41
_OUT = (160, 120)
_S = 2
_NOMINAL = CameraIntrinsics.from_hfov(45.0, *_OUT)


@pytest.fixture(scope="module")
def world(gl_backend):
    payload = PayloadConfig(
        ir=supersampled_intrinsics(_NOMINAL, _S), visual=CameraIntrinsics.from_hfov(60, *_OUT)
    )
    config = WorldConfig(
        terrain=Terrain(np.zeros((_N, _N)), 2.0),
        land_cover=LandCover(np.zeros((_N, _N), np.uint8), 2.0),
        fires=(FireConfig("f1", (40.0, 46.0), diameter_m=2.0),),
        vehicles=(VehicleConfig("heliv", "heliv", (40.0, 20.0, 15.0), 90.0, payload=payload),),
        clutter=ClutterConfig(density_scale=0.0, buildings=0, road_vehicles=0),
        texture_texels_per_m=1.0,
        timestep_s=0.01,
        offscreen_px=(_OUT[0] * _S, _OUT[1] * _S),
    )
    w = build_world(config, np.random.default_rng(0))
    w.point_gimbal("heliv", np.array([40.0, 46.0, 0.5]))
    w.advance_to(2.0)
    return w


def test_infrared_chain_returns_its_image_its_truth_and_pixel_depth(world):
    with InfraredChain(world, "heliv", _NOMINAL, np.random.default_rng(1), supersample=_S) as c:
        f = c.capture()
        r = c._r
        full = world.render(r, "heliv", "ir", rgb=False, depth=True, segmentation=True)
    h, w = _OUT[1], _OUT[0]
    assert f.sensor == "ir" and f.image.shape == (h, w) and f.image.dtype == np.uint16
    assert f.display.dtype == np.uint8 and f.truth.shape == (h, w)
    assert f.truth.any() and not f.truth.all()  # the fire is in view, not everywhere
    # the depth of each output pixel is the nearest surface of its S x S render block
    want = full.depth_m.reshape(h, _S, w, _S).min(axis=(1, 3))
    assert np.array_equal(f.depth_m, want)
    assert f.intrinsics == _NOMINAL
    assert np.allclose(f.pose_true.position_m, world.sensor_pose_true("heliv", "ir").position_m)


def test_infrared_truth_is_the_burning_temperature_rule(world):
    chain = InfraredChain(world, "heliv", _NOMINAL, np.random.default_rng(1), supersample=_S)
    try:
        frame = world.render(chain._r, "heliv", "ir", rgb=False, depth=True, segmentation=True)
        img = chain.camera.image_from_frame(world, frame, world.sensor_pose_true("heliv", "ir"))
        f = chain.capture()
    finally:
        chain.close()
    assert np.array_equal(f.truth, img.temperature_k >= BURNING_K)


@pytest.mark.parametrize("rendering", ["lit_colours", "physical"])
def test_visual_chain_renderings_see_the_fire_and_repeat_with_the_seed(world, rendering):
    frames = []
    for _ in range(2):
        with VisualChain(
            world,
            "heliv",
            np.random.default_rng(4),
            rendering=rendering,
            radiance_rng=np.random.default_rng(5),
        ) as c:
            frames.append(c.capture())
    a, b = frames
    assert a.sensor == "visual" and a.image.shape == (_OUT[1], _OUT[0], 3)
    assert a.image.dtype == np.uint8 and a.truth.any() and not a.truth.all()
    assert np.array_equal(a.image, b.image) and np.array_equal(a.truth, b.truth)
    assert a.depth_m.shape == a.truth.shape and np.isfinite(a.depth_m[a.truth]).all()
    # the truth's pixels are where the fire is: its centre projects inside their box
    k, pose = a.intrinsics, a.pose_true
    p = pose.rotation.T @ (np.array([40.0, 46.0, 0.5]) - pose.position_m)
    u, v = k.fx_px * p[0] / p[2] + k.cx_px, k.fy_px * p[1] / p[2] + k.cy_px
    rows, cols = np.nonzero(a.truth)
    assert cols.min() - 2 <= u <= cols.max() + 2 and rows.min() - 2 <= v <= rows.max() + 2


def test_chain_errors_name_the_field(world):
    with pytest.raises(SensorError, match="rendering"):
        VisualChain(world, "heliv", np.random.default_rng(0), rendering="raytraced")
    with pytest.raises(SensorError, match="radiance_rng"):
        VisualChain(world, "heliv", np.random.default_rng(0), rendering="physical")
    with pytest.raises(SensorError, match="camera kind"):
        make_camera_chain("uv", world, "heliv", np.random.default_rng(0))
    with pytest.raises(SensorError, match="intrinsics"):
        make_camera_chain("ir", world, "heliv", np.random.default_rng(0))
