"""Ground truth of "fire in view" (sensors.truth): the UV field of view's edges and range,
occlusion by a building and a ridge, the truth of each camera's pixels, the halo."""

import math

import numpy as np
import pytest

from scenes import (
    ClutterConfig,
    DistractorConfig,
    FireConfig,
    PayloadConfig,
    SunConfig,
    Terrain,
    VehicleConfig,
    WorldConfig,
    build_world,
)
from scenes.cameras import SensorMount
from scenes.landcover import LandCover
from scenes.radiance import fire_tongues
from sensors.truth import BURNING_K, HALO_PX, halo, ir_fire_pixels, uv_fire_in_view
from sensors.uv import UVDetectorModel

_N = 41  # an 82 m field
_MODEL = UVDetectorModel()  # apertures and range from the mount: 40 x 40 deg, 150 m


def _world(fires, distractors=(), *, elevation=None, pitch_deg=0.0):
    z = np.zeros((_N, _N)) if elevation is None else elevation
    payload = PayloadConfig(uv_mount=SensorMount(40.0, 40.0, 150.0), uv_pitch_deg=pitch_deg)
    config = WorldConfig(
        terrain=Terrain(z, 2.0),
        land_cover=LandCover(np.zeros((_N, _N), np.uint8), 2.0),
        fires=tuple(fires),
        distractors=tuple(distractors),
        vehicles=(VehicleConfig("marvin", "marvin", (41.0, 41.0, 30.0), payload=payload),),
        wind_m_s=(0.0, 0.0),
        sun=SunConfig(),
        clutter=ClutterConfig(density_scale=0.0, buildings=0, road_vehicles=0),
        texture_texels_per_m=1.0,
        timestep_s=0.02,
        offscreen_px=(64, 48),
    )
    world = build_world(config, np.random.default_rng(0))
    world.advance_to(1.0)
    return world


def _hover(world, xy, height_m):
    world.place_vehicle("marvin", np.array([xy[0], xy[1], height_m]), 0.0)
    world.advance_to(world.time_s + 0.1)


@pytest.fixture(scope="module")
def one_fire():
    return _world([FireConfig("f", (41.0, 41.0), 1.0, smoke_puffs=0)])


def test_a_fire_below_is_in_view_at_its_range(one_fire):
    _hover(one_fire, (41.0, 41.0), 30.0)
    t = uv_fire_in_view(one_fire, "marvin", _MODEL)
    assert t.in_view and t.fire_ids == ("f",)
    site = one_fire.sensor_pose_true("marvin", "uv").position_m
    tongues, _ = fire_tongues(one_fire.fires[0], one_fire.time_s)
    top = max(tg.base_m[2] + 0.95 * tg.height_m for tg in tongues)
    assert site[2] - top - 0.1 <= t.range_m <= site[2] - tongues[0].base_m[2]


def test_the_field_of_views_edge_decides(one_fire):
    # level sensor looking down with a 40 deg square field: a point on the ground 20 deg off
    # nadir is at its edge; the fire (1 m across, ~1 m of flame) is in view just inside, out
    # of view beyond it
    h = 20.0
    edge = h * math.tan(math.radians(20.0))
    _hover(one_fire, (41.0 - edge + 1.5, 41.0), h)  # the fire 1.5 m inside the edge
    assert uv_fire_in_view(one_fire, "marvin", _MODEL).in_view
    _hover(one_fire, (41.0 - edge - 2.5, 41.0), h)  # and 2.5 m beyond it
    assert not uv_fire_in_view(one_fire, "marvin", _MODEL).in_view


def test_range_limits_what_is_in_view(one_fire):
    _hover(one_fire, (41.0, 41.0), 30.0)
    short = UVDetectorModel(range_m=10.0)
    assert not uv_fire_in_view(one_fire, "marvin", short).in_view


def test_a_building_and_a_ridge_hide_the_fire():
    # MARVIN 4 m up, its sensor pitched 85 deg: looking east along the ground at the fire
    fire = FireConfig("f", (62.0, 41.0), 1.5, smoke_puffs=0)
    house = DistractorConfig("house", "hot_roof", (40.0, 41.0), yaw_deg=90.0)
    world = _world([fire], [house], pitch_deg=85.0)
    world.place_vehicle("marvin", np.array([20.0, 41.0, 4.5]), 0.0)
    world.advance_to(world.time_s + 0.1)
    assert not uv_fire_in_view(world, "marvin", _MODEL).in_view
    world.place_vehicle("marvin", np.array([48.0, 41.0, 4.5]), 0.0)  # past the house
    world.advance_to(world.time_s + 0.1)
    assert uv_fire_in_view(world, "marvin", _MODEL).in_view
    ridge = np.zeros((_N, _N))
    ridge[:, 19:22] = 6.0
    world = _world([fire], elevation=ridge, pitch_deg=85.0)
    world.place_vehicle("marvin", np.array([20.0, 41.0, 4.5]), 0.0)
    world.advance_to(world.time_s + 0.1)
    assert not uv_fire_in_view(world, "marvin", _MODEL).in_view


def test_a_fire_not_burning_is_not_in_view():
    world = _world([FireConfig("f", (41.0, 41.0), 1.0, smoke_puffs=0, start_s=100.0)])
    _hover(world, (41.0, 41.0), 30.0)
    t = uv_fire_in_view(world, "marvin", _MODEL)
    assert not t.in_view and t.range_m is None and t.fire_ids == ()


def test_pixel_truth_and_the_halo():
    temp = np.full((20, 20), 300.0)
    temp[10, 10] = BURNING_K
    temp[5, 5] = BURNING_K - 1.0
    mask = ir_fire_pixels(temp)
    assert mask.sum() == 1 and mask[10, 10]
    band = halo(mask)
    assert not band[10, 10] and band.sum() == (2 * HALO_PX + 1) ** 2 - 1
