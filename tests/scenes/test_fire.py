"""Fire sources: physics functions, configuration checks, and the fire as a world entity
(flame pools shown at ignition and fire-coloured, flicker at 1.5 / sqrt(D), smoke drifting with
the wind, spreading fires growing, burning footprint truth)."""

import math
from dataclasses import dataclass

import numpy as np
import pytest

from scenes import (
    CameraIntrinsics,
    ClutterConfig,
    FireConfig,
    FireError,
    PayloadConfig,
    SceneRenderer,
    Terrain,
    VehicleConfig,
    WorldConfig,
    WorldError,
    build_world,
)
from scenes.fire import (
    flame_emissivity,
    flame_height_m,
    flame_temperature_k,
    uv_radiant_intensity_w_sr,
)
from scenes.landcover import LandCover

_PX = (160, 120)
_N = 41  # 41 x 41 DEM samples at 2 m: an 82 m square field
_NO_CLUTTER = ClutterConfig(density_scale=0.0, buildings=0, road_vehicles=0)


@dataclass(frozen=True)
class _Grid:
    """A fuser-like grid, duck-typed as World.burning_footprint takes it."""

    origin_m: tuple[float, float]
    resolution_m: float
    shape: tuple[int, int]


def _world(fires, *, vehicles=(), wind=(2.0, 1.0), timestep_s=0.5, seed=0):
    """A flat, all-grass (always flammable) field without clutter."""
    config = WorldConfig(
        terrain=Terrain(np.zeros((_N, _N)), 2.0),
        land_cover=LandCover(np.zeros((_N, _N), np.uint8), 2.0),
        fires=tuple(fires),
        vehicles=tuple(vehicles),
        wind_m_s=wind,
        clutter=_NO_CLUTTER,
        texture_texels_per_m=1.0,
        timestep_s=timestep_s,
        offscreen_px=_PX,
    )
    return build_world(config, np.random.default_rng(seed))


def _shown(model, ids):
    return model.geom_rgba[ids, 3] > 0.0


def _interior(mask):
    """Pixels of ``mask`` whose 8 neighbours are in it too (no anti-aliased edge pixels)."""
    padded = np.pad(mask, 1)
    h, w = mask.shape
    out = mask.copy()
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            out &= padded[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]
    return out


# ------------------------------------------------------------------------ physics functions


def test_heskestad_flame_height_and_its_floor():
    # Q = 1000 kW, D = 1 m: L = 0.235 * 1000^0.4 - 1.02 * 1 = 0.235 * 15.8489 - 1.02 = 2.7045 m
    assert flame_height_m(1000.0, 1.0) == pytest.approx(2.7045, abs=1e-4)
    # Q = 2400 kW, D = 2 m: 0.235 * 2400^0.4 = 0.235 * 22.4949 = 5.2863; minus 2.04 -> 3.2463 m
    assert flame_height_m(2400.0, 2.0) == pytest.approx(3.2463, abs=1e-4)
    # a weak, wide fire: the correlation goes negative, the floor 0.3 D holds
    assert flame_height_m(100.0, 2.0) == pytest.approx(0.6)
    assert flame_height_m(0.0, 4.0) == pytest.approx(1.2)
    assert flame_height_m(-50.0, 4.0) == pytest.approx(1.2)  # negative heat release = none
    # higher heat release, taller flames
    heights = [flame_height_m(q, 1.0) for q in (500.0, 1000.0, 2000.0, 4000.0)]
    assert np.all(np.diff(heights) > 0)


def test_temperature_profile_runs_from_base_to_tip_monotonically():
    cfg = FireConfig("f", (0.0, 0.0))
    assert cfg.base_temperature_k - 273.15 == pytest.approx(1100.0)
    assert cfg.tip_temperature_k - 273.15 == pytest.approx(300.0)
    z = np.linspace(0.0, 1.0, 21)
    t = flame_temperature_k(z, cfg.base_temperature_k, cfg.tip_temperature_k)
    assert t.shape == z.shape
    assert t[0] == pytest.approx(1373.15) and t[-1] == pytest.approx(573.15)
    assert np.all(np.diff(t) < 0.0)
    assert t[10] == pytest.approx(0.5 * (1373.15 + 573.15))  # linear: the middle is the mean
    # outside the flame the profile holds its end values
    out = flame_temperature_k(np.array([-0.5, 1.5]), 1373.15, 573.15)
    np.testing.assert_allclose(out, [1373.15, 573.15])


def test_emissivity_grows_with_thickness_in_the_unit_interval():
    kappa = 0.8
    thickness = np.array([0.0, 0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0])
    eps = flame_emissivity(thickness, kappa)
    assert eps[0] == 0.0
    assert np.all(np.diff(eps) > 0.0)
    assert np.all((eps >= 0.0) & (eps < 1.0))
    assert flame_emissivity(1.0 / kappa, kappa) == pytest.approx(1.0 - math.exp(-1.0))
    np.testing.assert_allclose(eps, 1.0 - np.exp(-kappa * thickness))
    assert flame_emissivity(-1.0, kappa) == 0.0  # no negative thickness
    # a more absorbing flame is more emissive at the same thickness
    assert flame_emissivity(1.0, 1.6) > flame_emissivity(1.0, 0.8)


def test_uv_radiant_intensity_is_proportional_to_heat_release():
    base = uv_radiant_intensity_w_sr(1000.0)
    assert base > 0.0
    for q in (10.0, 250.0, 3000.0, 1e5):
        assert uv_radiant_intensity_w_sr(q) == pytest.approx(base * q / 1000.0, rel=1e-12)
    assert uv_radiant_intensity_w_sr(0.0) == 0.0


# ------------------------------------------------------------------------ configuration


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(fire_id="bad id"), "fire_id"),
        (dict(fire_id=""), "fire_id"),
        (dict(fire_id="a/b"), "fire_id"),
        (dict(centre_xy_m=(float("nan"), 1.0)), "centre_xy_m"),
        (dict(centre_xy_m=(1.0, 2.0, 3.0)), "centre_xy_m"),
        (dict(diameter_m=-1.0), "diameter_m"),
        (dict(diameter_m=0.0), "diameter_m"),
        (dict(heat_release_kw_m2=float("inf")), "heat_release_kw_m2"),
        (dict(absorption_per_m=-0.1), "absorption_per_m"),
        (dict(start_s=float("nan")), "start_s"),
        (dict(base_temperature_k=900.0, tip_temperature_k=1200.0), "tip_temperature_k"),
        (dict(max_tongues=0), "max_tongues"),
        (dict(smoke_puffs=-1), "smoke_puffs"),
    ],
)
def test_bad_fire_configuration_names_the_field(kwargs, field):
    args = dict(fire_id="f1", centre_xy_m=(1.0, 2.0)) | kwargs
    with pytest.raises(FireError, match=field):
        FireConfig(**args)


def test_good_fire_configuration_is_accepted():
    cfg = FireConfig("grass_fire-2", (10.0, -3.5), diameter_m=2.0, start_s=-1.0, smoke_puffs=0)
    assert cfg.fire_id == "grass_fire-2" and cfg.diameter_m == 2.0


# ------------------------------------------------------------------------ in the world


def test_flames_hidden_before_ignition_then_bright_and_fire_coloured(gl_backend):
    centre = np.array([40.0, 46.0])
    fire = FireConfig("f1", tuple(centre), diameter_m=2.0, start_s=1.0)
    payload = PayloadConfig(visual=CameraIntrinsics.from_hfov(60.0, *_PX))
    heli = VehicleConfig("heliv", "heliv", (40.0, 32.0, 8.0), start_yaw_deg=90.0, payload=payload)
    world = _world([fire], vehicles=[heli], timestep_s=0.01)
    entity = world.fires[0]
    flame_ids = np.concatenate([entity.geom_ids(k) for k in ("core", "flame", "tip", "ember")])
    assert not _shown(world.model, flame_ids).any()
    world.point_gimbal("heliv", np.array([*centre, 1.5]))  # oblique view from 14 m south
    world.advance_to(0.9)  # the gimbal settles; the fire has not started
    assert not _shown(world.model, flame_ids).any()
    assert np.all(world.model.geom_pos[flame_ids, 2] < -100.0)  # parked under the terrain
    assert not world.truth().fires[0].burning
    cam = world.camera_id("heliv", "visual")
    own = world.vehicles["heliv"].body_geom_ids()
    with SceneRenderer(world.model, *_PX, backend=gl_backend) as renderer:
        before = renderer.render(world.data, cam, segmentation=True, hidden_geoms=own)
        world.advance_to(2.0)
        after = renderer.render(world.data, cam, segmentation=True, hidden_geoms=own)
    assert not world.category_mask(before.geom_id, "flame", "embers").any()
    # burning: one tongue per flame-placement cell (up to the pool), each with core, body, tip
    assert world.truth().fires[0].burning
    n_shown = int(_shown(world.model, entity.geom_ids("flame")).sum())
    n_cells = len(entity.spread.burning_cells_xy(world.time_s))
    assert n_shown == min(fire.max_tongues, n_cells) >= 4
    for kind in ("core", "flame", "tip", "ember"):
        assert int(_shown(world.model, entity.geom_ids(kind)).sum()) == n_shown
    flame = world.category_mask(after.geom_id, "flame")
    assert flame.sum() >= 50
    assert {world.geom_label(int(g)) for g in np.unique(after.geom_id[flame])} == {("flame", "f1")}
    rgb = after.rgb.astype(np.float64)
    lum = rgb.mean(axis=-1)
    assert np.median(lum[flame]) > 1.3 * np.median(lum[~flame])  # brighter than the scene
    px = rgb[_interior(flame)]  # edge pixels blend with the background (anti-aliasing)
    assert len(px) >= 30
    assert np.mean((px[:, 0] >= px[:, 1]) & (px[:, 1] >= px[:, 2])) > 0.95  # R >= G >= B
    assert np.median(px[:, 0]) > 230.0
    # the core (median over its pixels) is yellow-white, the tips orange-red
    core = rgb[np.isin(after.geom_id, entity.geom_ids("core"))]
    tip = rgb[np.isin(after.geom_id, entity.geom_ids("tip"))]
    assert len(core) >= 20 and len(tip) >= 20
    core_r, core_g, core_b = np.median(core, axis=0)
    tip_r, tip_g, tip_b = np.median(tip, axis=0)
    assert core_r > 240.0 and core_g > 200.0 and core_b > 100.0
    assert tip_r > 200.0 and tip_g / tip_r < core_g / core_r - 0.2
    assert tip_b / tip_r < 0.25
    # the smoke above is grey, never fire-coloured
    smoke = rgb[np.isin(after.geom_id, entity.geom_ids("smoke"))]
    assert len(smoke) > 0
    assert np.abs(smoke.mean(axis=0) - smoke.mean()).max() < 20.0


def test_flame_heights_flicker_at_the_puffing_frequency():
    """f = 1.5 / sqrt(D): D = 4 m puffs at 0.75 Hz.

    20 s at 30 Hz (frequency resolution 0.05 Hz) of the 12 tongues' heights; the periodograms
    (Hann window) are averaged over tongues and smoothed over 5 bins. Tolerance 15 % (3 bins):
    over 20 seeds the peak fell within 7 %.
    """
    d = 4.0
    fire = FireConfig("f", (40.0, 40.0), diameter_m=d, max_tongues=12, smoke_puffs=0)
    fs, n = 30.0, 600
    world = _world([fire], timestep_s=1.0 / fs, seed=3)
    ids = world.fires[0].geom_ids("flame")
    heights = np.empty((n, ids.size))
    for k in range(n):
        world.advance_to(k / fs)
        heights[k] = world.model.geom_size[ids, 2]
    assert world.time_s == pytest.approx((n - 1) / fs)
    assert _shown(world.model, ids).all()  # the 12-cell fire fills the 12-tongue pool
    truth = world.truth().fires[0]
    # the half-heights flicker about half the Heskestad height (flicker factors of mean 1)
    assert heights.mean() == pytest.approx(0.5 * truth.flame_height_m, rel=0.1)
    assert heights.std() > 0.1 * heights.mean()
    x = (heights - heights.mean(axis=0)) * np.hanning(n)[:, None]
    power = (np.abs(np.fft.rfft(x, axis=0)) ** 2).mean(axis=1)
    power = np.convolve(power, np.ones(5) / 5.0, mode="same")
    freq = np.fft.rfftfreq(n, 1.0 / fs)
    band = freq > 0.2  # above the slow drift
    peak = freq[band][np.argmax(power[band])]
    assert peak == pytest.approx(1.5 / math.sqrt(d), rel=0.15)


@pytest.mark.parametrize("wind", [(2.0, 1.0), (-3.0, 0.5)])
def test_smoke_rises_and_drifts_with_the_wind(wind):
    fire = FireConfig("f", (40.0, 40.0), diameter_m=2.0, smoke_puffs=8)
    world = _world([fire], wind=wind)
    ids = world.fires[0].geom_ids("smoke")
    for t in (3.0, 7.5, 12.0):
        world.advance_to(t)
        truth = world.truth().fires[0]
        shown = _shown(world.model, ids)
        assert shown.sum() >= 6
        pos = world.model.geom_pos[ids[shown]]
        offset = pos - truth.centre_m
        assert np.all(offset[:, 2] >= truth.flame_height_m - 1e-9)  # born above the flames
        mean_xy = offset[:, :2].mean(axis=0)
        w = np.asarray(wind)
        cos = mean_xy @ w / (np.linalg.norm(mean_xy) * np.linalg.norm(w))
        assert cos > 0.99
        assert np.linalg.norm(mean_xy) > 2.0
        # each puff drifts with the wind while it rises: the higher, the further downwind
        # and the fainter
        order = np.argsort(offset[:, 2])
        along = offset[order, :2] @ (w / np.linalg.norm(w))
        assert np.all(np.diff(along) > 0.0)
        alpha = world.model.geom_rgba[ids[shown], 3][order]
        assert np.all(np.diff(alpha) < 0.0)


def test_spreading_fire_grows_and_its_footprint_is_the_truth():
    fire = FireConfig("g", (40.0, 30.0), diameter_m=1.0, start_s=5.0, spread=True)
    world = _world([fire], wind=(2.0, 1.0))
    entity = world.fires[0]
    pool = np.concatenate([entity.geom_ids(k) for k in ("core", "flame", "tip")])
    grid = _Grid((-0.3, 0.2), 0.7, (117, 117))  # covers the field, off the spread grid's lines
    areas, shown, centres = [], [], []
    for t in (6.0, 60.0, 120.0, 240.0, 360.0):
        world.advance_to(t)
        truth = world.truth().fires[0]
        assert truth.burning
        areas.append(truth.area_m2)
        shown.append(int(_shown(world.model, pool).sum()))
        centres.append(truth.centre_m[:2])
        footprint = world.burning_footprint(grid)
        assert footprint.shape == grid.shape
        assert footprint.min() >= 0.0 and footprint.max() <= 1.0
        assert footprint.sum() * grid.resolution_m**2 == pytest.approx(truth.area_m2, rel=1e-5)
        assert truth.heat_release_kw == pytest.approx(fire.heat_release_kw_m2 * truth.area_m2)
        assert truth.diameter_m == pytest.approx(math.sqrt(4.0 * truth.area_m2 / math.pi))
    assert areas[0] == pytest.approx(1.0)  # ignited: the one 1 m cell under the 1 m fire
    assert np.all(np.diff(areas) > 0.0)
    assert areas[-1] > 50.0
    assert shown[0] == 3  # one tongue: core, body, tip
    assert shown[-1] == 3 * fire.max_tongues
    assert np.all(np.diff(shown) >= 0) and shown[2] > shown[0]
    # the fire runs downwind
    drift = centres[-1] - centres[0]
    assert drift @ np.array([2.0, 1.0]) / math.hypot(2.0, 1.0) > 1.0


def test_static_fire_footprint_and_centre():
    d = 6.0
    fire = FireConfig("s", (20.5, 60.25), diameter_m=d, start_s=2.0)
    world = _world([fire])
    grid = _Grid((0.0, 0.0), 0.5, (164, 164))
    assert world.burning_footprint(grid).sum() == 0.0  # not yet ignited
    world.advance_to(3.0)
    truth = world.truth().fires[0]
    area = world.burning_footprint(grid).sum() * grid.resolution_m**2
    assert area == pytest.approx(math.pi * d * d / 4.0, rel=0.01)
    np.testing.assert_allclose(truth.centre_m[:2], fire.centre_xy_m, atol=1e-9)
    assert truth.centre_m[2] == pytest.approx(0.0, abs=1e-2)  # on the flat terrain
    assert truth.flame_height_m == pytest.approx(
        flame_height_m(truth.heat_release_kw, truth.diameter_m)
    )
    assert truth.uv_radiant_intensity_w_sr == pytest.approx(
        uv_radiant_intensity_w_sr(truth.heat_release_kw)
    )
    world.advance_to(300.0)  # a static fire neither grows nor dies
    later = world.truth().fires[0]
    assert later.area_m2 == truth.area_m2
    assert world.burning_footprint(grid).sum() * grid.resolution_m**2 == pytest.approx(area)


@pytest.mark.parametrize("d", [1.0, 3.0])
def test_static_fire_truth_area_and_centre_match_its_footprint(d):
    fire = FireConfig("s", (40.0, 40.0), diameter_m=d)
    world = _world([fire])
    truth = world.truth().fires[0]
    grid = _Grid((0.0, 0.0), 0.5, (164, 164))
    footprint_area = world.burning_footprint(grid).sum() * grid.resolution_m**2
    assert truth.area_m2 == pytest.approx(footprint_area, rel=0.1)
    assert truth.area_m2 == pytest.approx(math.pi * d * d / 4.0, rel=0.1)
    np.testing.assert_allclose(truth.centre_m[:2], fire.centre_xy_m, atol=0.25)


# ------------------------------------------------------------------- ignition needs fuel


def _pond_world(fuel_search_m):
    """A spreading fire at the centre of a 10 m x 6 m pond on an otherwise grass field."""
    classes = np.zeros((_N, _N), np.uint8)  # 2 m cells over the 82 m field
    classes[17:20, 18:23] = 6  # water: x 36-46 m, y 34-40 m
    config = WorldConfig(
        terrain=Terrain(np.zeros((_N, _N)), 2.0),
        land_cover=LandCover(classes, 2.0),
        fires=(FireConfig("f", (41.0, 37.0), 1.0, spread=True, fuel_search_m=fuel_search_m),),
        clutter=_NO_CLUTTER,
        texture_texels_per_m=1.0,
        offscreen_px=_PX,
    )
    return build_world(config, np.random.default_rng(0))


def test_a_spreading_fire_on_water_moves_to_the_nearest_fuel_or_is_an_error():
    with pytest.raises(WorldError, match=r"fires\[0\] \('f'\).*water.*fuel_search_m \(0 m\)"):
        _pond_world(0.0)
    with pytest.raises(WorldError, match=r"within its fuel_search_m \(2 m\)"):
        _pond_world(2.0)  # the shore is 3 m away, the nearest grass cell's centre 4 m
    world = _pond_world(10.0)
    # the nearest grass cell centres lie 4 m south (41, 33) and 4 m north (41, 41); the first
    # in row-major order (south) is taken
    (fire,) = world.config.fires
    assert fire.centre_xy_m == (41.0, 33.0)
    assert world.land_cover.class_at(np.array(fire.centre_xy_m)) == 0
    with pytest.raises(FireError, match=r"fuel_search_m: must be finite and >= 0"):
        FireConfig("f", (0.0, 0.0), 1.0, fuel_search_m=-1.0)
