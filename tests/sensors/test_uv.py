"""UV fire detector: ray-cast irradiance (inverse square, angular response, occlusion by
objects, terrain and smoke, convergence with the ray count, UV distractors) and the tube
(dead-time-corrected counting statistics, gate decisions, seeded determinism)."""

import itertools
import math

import mujoco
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
from scenes.world import WorldError
from sensors.errors import SensorError
from sensors.uv import (
    SAMPLINGS,
    UVDetector,
    UVDetectorModel,
    angular_response,
    count_moments,
    detection_probability,
    gate_counts,
    gate_detection_probability,
    observed_rate_cps,
    ray_pattern,
    read_tube,
    simulate_pulse_times,
    true_rate_cps,
    uv_irradiance,
)

_N = 41  # 41 x 41 DEM samples at 2 m: an 82 m square field
_NO_CLUTTER = ClutterConfig(density_scale=0.0, buildings=0, road_vehicles=0)
_CENTRE = (41.0, 41.0)


def _world(fires=(), distractors=(), *, elevation=None, pitch_deg=0.0, range_m=150.0, sun=None):
    """A field without clutter, no wind (flames upright), MARVIN with a configurable mount."""
    z = np.zeros((_N, _N)) if elevation is None else elevation
    payload = PayloadConfig(uv_mount=SensorMount(40.0, 40.0, range_m), uv_pitch_deg=pitch_deg)
    config = WorldConfig(
        terrain=Terrain(z, 2.0),
        land_cover=LandCover(np.zeros((_N, _N), np.uint8), 2.0),
        fires=tuple(fires),
        distractors=tuple(distractors),
        vehicles=(VehicleConfig("marvin", "marvin", (41.0, 41.0, 30.0), payload=payload),),
        wind_m_s=(0.0, 0.0),
        sun=sun or SunConfig(),
        clutter=_NO_CLUTTER,
        texture_texels_per_m=1.0,
        timestep_s=0.02,
        offscreen_px=(64, 48),
    )
    return build_world(config, np.random.default_rng(0))


def _place_site(world, site_m, yaw_rad=0.0):
    """Put MARVIN so that its UV sensor sits at ``site_m`` (level, hovering)."""
    heli = world.vehicles["marvin"]
    world.place_vehicle("marvin", np.asarray(site_m, float), yaw_rad)
    offset = world.data.site_xpos[heli.uv_site] - world.data.xpos[heli.body_id]
    world.place_vehicle("marvin", np.asarray(site_m, float) - offset, yaw_rad)


def _site(world):
    heli = world.vehicles["marvin"]
    return (
        world.data.site_xpos[heli.uv_site].copy(),
        world.data.site_xmat[heli.uv_site].reshape(3, 3).copy(),
    )


def _flames(world, i=0):
    """Shown flame geoms of fire i (core, body, tip)."""
    f = world.fires[i]
    ids = np.concatenate([f.geom_ids("core"), f.geom_ids("flame"), f.geom_ids("tip")])
    return ids[world.model.geom_rgba[ids, 3] > 0]


def _centroid(world, i=0):
    """The flame centroid (volume-weighted centre of the shown flame geoms)."""
    ids = _flames(world, i)
    vol = np.prod(world.model.geom_size[ids], axis=1)
    return (vol[:, None] * world.data.geom_xpos[ids]).sum(axis=0) / vol.sum()


def _expected(world, model, i=0):
    """R(theta) I / d^2 for fire i from the sensor's current pose."""
    pos, rot = _site(world)
    v = _centroid(world, i) - pos
    d = np.linalg.norm(v)
    theta = math.acos(float(v @ rot[:, 2]) / d)
    intensity = world.truth().fires[i].uv_radiant_intensity_w_sr
    r = float(angular_response(np.array([theta]), model.half_response_deg, model.response)[0])
    return r * intensity / d**2


def _fire_e(irr, fire_id="f"):
    return sum(c.irradiance_w_m2 for c in irr.contributions if c.source_id == fire_id)


def _above_fire(world, height_m, i=0):
    c = _centroid(world, i)
    _place_site(world, [c[0], c[1], c[2] + height_m])


@pytest.fixture(scope="module")
def nadir_world():
    """One small fire (1 m, no smoke) in the middle of a flat field."""
    return _world([FireConfig("f", _CENTRE, 1.0, smoke_puffs=0)])


# -------------------------------------------------------------------------------- the model
@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("aperture_x_deg", 0.0),
        ("aperture_y_deg", 180.0),
        ("range_m", -1.0),
        ("response", "flat"),
        ("half_response_deg", 0.0),
        ("half_response_deg", 90.0),
        ("n_rays", 0),
        ("n_rays", 2.5),
        ("sampling", "random"),
        ("silhouette_rays", 4),
        ("flame_sampling", "random"),
        ("sensitivity_cps_per_w_m2", -1.0),
        ("background_cpm", -10.0),
        ("background_cpm", math.nan),
        ("dead_time_s", -0.01),
        ("integration_s", 0.0),
        ("gate_s", 0.3),
        ("threshold_counts", 0),
        ("threshold_counts", True),
        ("smoke_transmittance", 1.5),
        ("max_smoke_crossings", -1),
    ],
)
def test_model_rejects_non_physical_parameters_by_name(field, value):
    with pytest.raises(SensorError, match=field):
        UVDetectorModel(**{field: value})


def test_tube_functions_reject_bad_input_by_name():
    with pytest.raises(SensorError, match="irradiance_w_m2"):
        true_rate_cps(-1e-3, 1e4, 10.0)
    with pytest.raises(SensorError, match="true_rate_cps"):
        observed_rate_cps(-1.0, 0.01)
    with pytest.raises(SensorError, match="duration_s"):
        simulate_pulse_times(1.0, 0.01, 0.0, np.random.default_rng(0))
    with pytest.raises(SensorError, match="threshold_counts"):
        gate_detection_probability(1.0, 0, 1.0, 0.01)
    with pytest.raises(SensorError, match="rng"):
        UVDetector(UVDetectorModel(), rng=0)


def test_vehicle_without_uv_sensor_is_a_clear_error():
    world = _world()
    with pytest.raises(WorldError, match="no vehicle 'heliv'"):
        UVDetector(UVDetectorModel(), np.random.default_rng(0)).read(world, "heliv")


def test_model_takes_open_apertures_from_the_mount():
    m = UVDetectorModel(aperture_x_deg=30.0).with_mount(SensorMount(40.0, 20.0, 60.0))
    assert (m.aperture_x_deg, m.aperture_y_deg, m.range_m) == (30.0, 20.0, 60.0)
    with pytest.raises(SensorError, match="with_mount"):
        ray_pattern(UVDetectorModel())


@pytest.mark.parametrize("sampling", SAMPLINGS)
def test_ray_pattern_covers_the_field_with_its_exact_solid_angle(sampling):
    model = UVDetectorModel(
        aperture_x_deg=40.0, aperture_y_deg=24.0, range_m=60.0, n_rays=1500, sampling=sampling
    )
    p = ray_pattern(model)
    u, v = math.tan(math.radians(20.0)), math.tan(math.radians(12.0))
    exact = 4.0 * math.atan(u * v / math.sqrt(1 + u * u + v * v))
    assert p.solid_angle_sr.sum() == pytest.approx(exact, rel=1e-12)
    assert p.field_sr == pytest.approx(exact, rel=1e-12)
    d = p.directions
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.all(np.abs(d[:, 0] / d[:, 2]) <= u + 1e-12)
    assert np.all(np.abs(d[:, 1] / d[:, 2]) <= v + 1e-12)
    # the rays fill the field: the x/z and y/z ranges reach within 5 % of the edges
    assert np.max(np.abs(d[:, 0] / d[:, 2])) > 0.95 * u
    assert np.max(np.abs(d[:, 1] / d[:, 2])) > 0.95 * v
    assert abs(p.n_rays - 1500) <= 40  # the stratified grid is the nx x ny nearest 1 500


def test_angular_response_shapes():
    half = 30.0
    th = np.radians([0.0, half, 60.0])
    for shape in ("cosine_power", "gaussian"):
        r = angular_response(th, half, shape)
        assert r[0] == pytest.approx(1.0)
        assert r[1] == pytest.approx(0.5)
        assert r[2] < 0.5
    p = math.log(0.5) / math.log(math.cos(math.radians(half)))
    assert angular_response(np.radians([20.0]), half)[0] == pytest.approx(
        math.cos(math.radians(20.0)) ** p
    )


# ---------------------------------------------------------------------------- irradiance
def test_analytic_fire_below_converges_to_r_i_over_d2():
    """E -> R(0) I / d^2 as the rays increase: a 1.5 m fire 30 m below (its flames span
    ~0.25 % of the 40 x 40 deg field). The error is the mean absolute relative error over 4
    jitter seeds; it falls from tens of percent (the fan hits the flame with a few rays, or
    none) to the stratified sampling error of the silhouette. Tolerance at 80 000 rays: 3 %.
    """
    world = _world([FireConfig("f", _CENTRE, 1.5, smoke_puffs=0)])
    _above_fire(world, 30.0)
    errors = []
    for n in (500, 2000, 20000, 80000):
        errs = []
        for seed in range(4):
            model = UVDetectorModel(n_rays=n, pattern_seed=seed)
            e = _fire_e(uv_irradiance(world, "marvin", model))
            expected = _expected(world, model.with_mount(world.uv_mount("marvin")))
            errs.append(abs(e / expected - 1.0))
        errors.append(float(np.mean(errs)))
    assert errors[0] > 0.1
    for a, b in itertools.pairwise(errors):
        assert b < a
    assert errors[-1] < 0.03


def test_partial_smoke_cover_converges_to_the_lens_fraction():
    """A puff covering part of the flame's disk: E / E_clear -> 1 - (1 - T) f_lens.

    One tongue seen along its axis has a disk silhouette of angular radius
    ``atan(a / sqrt(D^2 - c^2))`` (the tangent cone of an ellipsoid from an axial point); a
    spherical puff of the same angular radius, its centre one radius off the axis, covers
    ``f = (2 pi / 3 - sqrt(3) / 2) / pi = 0.391`` of it. Field 10 x 10 deg, 4 jitter seeds;
    tolerance at 32 000 rays: 1 %.
    """
    world = _world([FireConfig("f", _CENTRE, 1.0, max_tongues=1, smoke_puffs=1)])
    m, d = world.model, world.data
    body = world.fires[0].geom_ids("flame")[0]
    centre = d.geom_xpos[body].copy()
    a_m, c_m = m.geom_size[body, 0], m.geom_size[body, 2]
    _place_site(world, centre + np.array([0.0, 0.0, 30.0]))
    pos, _ = _site(world)
    dist = pos[2] - centre[2]
    alpha = math.atan(a_m / math.sqrt(dist**2 - c_m**2))
    puff = world.fires[0].geom_ids("smoke")[0]
    range_puff = 12.0  # metres from the sensor
    rho = range_puff * math.sin(alpha)
    off = range_puff * math.tan(alpha)  # centre one angular radius off the axis
    m.geom_pos[puff] = pos + np.array([off, 0.0, -range_puff])
    m.geom_size[puff] = [rho, rho, rho]
    m.geom_rbound[puff] = rho
    m.geom_rgba[puff, 3] = 0.3
    mujoco.mj_forward(m, d)
    t = 0.6
    f_lens = (2.0 * math.pi / 3.0 - math.sqrt(3.0) / 2.0) / math.pi
    target = 1.0 - (1.0 - t) * f_lens
    errors = []
    for n in (500, 2000, 8000, 32000):
        errs = []
        for seed in range(4):
            model = UVDetectorModel(
                n_rays=n,
                pattern_seed=seed,
                aperture_x_deg=10.0,
                aperture_y_deg=10.0,
                smoke_transmittance=t,
            )
            m.geom_rgba[puff, 3] = 0.3
            covered = _fire_e(uv_irradiance(world, "marvin", model))
            m.geom_rgba[puff, 3] = 0.0
            clear = _fire_e(uv_irradiance(world, "marvin", model))
            errs.append(abs(covered / clear - target))
        errors.append(float(np.mean(errs)))
    m.geom_rgba[puff, 3] = 0.0
    assert errors[-1] < 0.01
    assert errors[-1] < errors[0]
    assert errors[2] < errors[0]


def test_aimed_flame_sampling_never_misses_a_small_distant_flame():
    """A coarse fan (200 rays, ~2.8 deg apart) misses a 1.5 m fire (1.4 deg across from 60 m)
    at some heights; aimed sampling sees it at every height, within 1 % of R I / d^2, and
    still honours occlusion."""
    world = _world([FireConfig("f", _CENTRE, 1.5, smoke_puffs=0)])
    aimed = UVDetectorModel(n_rays=200, flame_sampling="aimed")
    resolved = aimed.with_mount(world.uv_mount("marvin"))
    fan = []
    for h in (30.0, 60.0, 100.0, 140.0):
        _above_fire(world, h)
        e = _fire_e(uv_irradiance(world, "marvin", aimed))
        assert e == pytest.approx(_expected(world, resolved), rel=0.01)
        fan.append(_fire_e(uv_irradiance(world, "marvin", UVDetectorModel(n_rays=200))))
    assert min(fan) == 0.0
    fire = FireConfig("f", (62.0, 41.0), 1.5, smoke_puffs=0)
    house = DistractorConfig("house", "hot_roof", (40.0, 41.0), yaw_deg=90.0)
    blocked = _world([fire], [house], pitch_deg=85.0)
    _oblique(blocked, 20.0)
    assert _fire_e(uv_irradiance(blocked, "marvin", aimed)) == 0.0


def test_inverse_square_doubling_the_distance_quarters_e():
    """A 2 m fire 20 m and 40 m below a 10 x 10 deg field (40 000 rays: > 2 000 on the
    flame): E(d) / E(2d) = 4 within 1.5 %."""
    world = _world([FireConfig("f", _CENTRE, 2.0, smoke_puffs=0)])
    model = UVDetectorModel(n_rays=40000, aperture_x_deg=10.0, aperture_y_deg=10.0)
    _above_fire(world, 20.0)
    near = _fire_e(uv_irradiance(world, "marvin", model))
    _above_fire(world, 40.0)
    far = _fire_e(uv_irradiance(world, "marvin", model))
    assert near / far == pytest.approx(4.0, rel=0.015)
    resolved = model.with_mount(world.uv_mount("marvin"))
    assert far == pytest.approx(_expected(world, resolved), rel=0.01)


@pytest.mark.parametrize("response", ["cosine_power", "gaussian"])
def test_angular_response_off_boresight_and_zero_outside_the_apertures(response):
    """2 m fires 0, 8, 16 deg off the boresight give R(theta) I / d^2 (80 000 rays, mean of
    two jitter seeds: within 3 %); one at 26 deg, outside the 40 deg aperture, gives 0. A fire
    whose centroid lies on the field's edge counts for about half its flame."""
    height = 30.0
    offsets = [height * math.tan(math.radians(a)) for a in (0.0, 8.0, 16.0, 26.0)]
    fires = [
        FireConfig(f"f{k}", (20.0, 41.0 + dx), 2.0, smoke_puffs=0) for k, dx in enumerate(offsets)
    ]
    world = _world(fires)
    c = _centroid(world, 0)
    _place_site(world, [c[0], c[1], c[2] + height])
    runs = [
        uv_irradiance(
            world, "marvin", UVDetectorModel(n_rays=80000, response=response, pattern_seed=seed)
        )
        for seed in (0, 1)
    ]
    resolved = UVDetectorModel(response=response).with_mount(world.uv_mount("marvin"))
    for k in range(3):
        e = np.mean([_fire_e(irr, f"f{k}") for irr in runs])
        assert e == pytest.approx(_expected(world, resolved, k), rel=0.03)
    irr = runs[0]
    assert _fire_e(irr, "f3") == 0.0
    assert irr.irradiance_w_m2 == pytest.approx(sum(c.irradiance_w_m2 for c in irr.contributions))
    edge = math.radians(20.0)
    world2 = _world([FireConfig("f", (20.0, 41.0), 2.0, smoke_puffs=0)])
    c = _centroid(world2)
    _place_site(world2, [c[0], c[1] - height * math.tan(edge), c[2] + height])
    e_edge = _fire_e(uv_irradiance(world2, "marvin", UVDetectorModel(n_rays=80000)))
    assert 0.3 < e_edge / _expected(world2, resolved) < 0.7


def _oblique(world, x_m):
    """MARVIN 4 m up at ``x_m``, its sensor pitched 85 deg (looking east, 5 deg down)."""
    world.place_vehicle("marvin", np.array([x_m, 41.0, 4.5]), 0.0)


def test_a_building_between_sensor_and_fire_kills_its_contribution():
    fire = FireConfig("f", (62.0, 41.0), 1.5, smoke_puffs=0)
    model = UVDetectorModel(n_rays=20000)
    clear = _world([fire], pitch_deg=85.0)
    _oblique(clear, 20.0)
    e_clear = _fire_e(uv_irradiance(clear, "marvin", model))
    resolved = model.with_mount(clear.uv_mount("marvin"))
    assert e_clear == pytest.approx(_expected(clear, resolved), rel=0.1)
    house = DistractorConfig("house", "hot_roof", (40.0, 41.0), yaw_deg=90.0)
    blocked = _world([fire], [house], pitch_deg=85.0)
    _oblique(blocked, 20.0)
    assert _fire_e(uv_irradiance(blocked, "marvin", model)) == 0.0
    _oblique(blocked, 48.0)  # past the house: the fire is back
    assert _fire_e(uv_irradiance(blocked, "marvin", model)) > 0.5 * e_clear


def test_a_terrain_ridge_hides_the_fire():
    ridge = np.zeros((_N, _N))
    ridge[:, 19:22] = 6.0  # a 6 m ridge along x = 38..44 m
    fire = FireConfig("f", (62.0, 41.0), 1.5, smoke_puffs=0)
    model = UVDetectorModel(n_rays=2000)
    world = _world([fire], elevation=ridge, pitch_deg=85.0)
    _oblique(world, 20.0)
    assert _fire_e(uv_irradiance(world, "marvin", model)) == 0.0
    _oblique(world, 50.0)  # between the ridge and the fire
    assert _fire_e(uv_irradiance(world, "marvin", model)) > 0.0


def test_smoke_attenuates_by_the_transmittance_per_puff():
    world = _world([FireConfig("f", _CENTRE, 1.0, smoke_puffs=3)])
    m, d = world.model, world.data
    _above_fire(world, 30.0)
    pos, _ = _site(world)
    puffs = world.fires[0].geom_ids("smoke")
    model = UVDetectorModel(n_rays=4000, smoke_transmittance=0.6)

    def stack(centres_below_sensor):
        m.geom_rgba[puffs, 3] = 0.0
        for g, below in zip(puffs, centres_below_sensor, strict=False):
            m.geom_pos[g] = pos - [0.0, 0.0, below]
            m.geom_size[g] = [3.0, 3.0, 3.0]
            m.geom_rbound[g] = 3.0
            m.geom_rgba[g, 3] = 0.4
        mujoco.mj_forward(m, d)
        return uv_irradiance(world, "marvin", model)

    clear = _fire_e(stack([]))
    for k, below in enumerate([[8.0], [8.0, 15.0], [8.0, 15.0, 22.0]], start=1):
        irr = stack(below)
        assert _fire_e(irr) == pytest.approx(clear * 0.6**k, rel=1e-9)
        assert irr.contributions[0].smoke_transmittance == pytest.approx(0.6**k)
    assert _fire_e(stack([10.0, 12.0])) == pytest.approx(clear * 0.36, rel=1e-9)  # overlapping
    assert _fire_e(stack([0.0])) == pytest.approx(clear * 0.6, rel=1e-9)  # sensor in the puff
    m.geom_rgba[puffs, 3] = 0.0


def test_casts_leave_the_world_model_unchanged(nadir_world):
    world = nadir_world
    _above_fire(world, 30.0)
    groups = world.model.geom_group.copy()
    UVDetector(UVDetectorModel(), np.random.default_rng(0)).read(world)
    assert np.array_equal(world.model.geom_group, groups)


def test_culling_gives_the_irradiance_of_a_plain_cast(monkeypatch):
    """The casts skip geoms out of the field, rays that reach no emitter and geoms a ray's
    cone misses; with all of that switched off (every geom a candidate, every group "wide",
    so every ray is cast against every visible solid geom at once) the result is the same."""
    import sensors.uv as uv

    world = _world(
        [FireConfig("f", _CENTRE, 2.0), FireConfig("g", (60.0, 60.0), 1.0)],
        [
            DistractorConfig("pond", "sun_glint_water", (52.0, 36.0)),
            DistractorConfig("house", "hot_roof", (30.0, 30.0)),
        ],
        sun=SunConfig(azimuth_deg=300.0, elevation_deg=70.0),
    )
    model = UVDetectorModel(n_rays=6000)
    poses = ([40.0, 41.0, 35.0], [45.0, 40.0, 20.0], [30.0, 50.0, 50.0])
    culled = []
    for p in poses:
        _place_site(world, p, 0.3)
        culled.append(uv_irradiance(world, "marvin", model))
    assert any(c.contributions for c in culled)
    cones = uv._cluster_cones

    def no_cones(*args):
        inverse, axis, half, wide = cones(*args)
        return inverse, axis, half, np.ones_like(wide)

    monkeypatch.setattr(uv, "_cluster_cones", no_cones)
    monkeypatch.setattr(uv, "_near_cone", lambda rel, *a: np.ones(len(rel), bool))
    for p, ref in zip(poses, culled, strict=True):
        _place_site(world, p, 0.3)
        plain = uv_irradiance(world, "marvin", model)
        assert plain.contributions == ref.contributions


# --------------------------------------------------------------------------- UV distractors
def test_an_active_arc_in_view_raises_the_counts():
    arc = DistractorConfig("arc", "electric_arc", (41.0, 41.0))
    world = _world([], [arc])
    ent = world.distractors[0]
    slots = [2.0 * k + 1.0 for k in range(40)]
    t_on = next(t for t in slots if ent.arc_active(t))
    t_off = next(t for t in slots if not ent.arc_active(t))
    model = UVDetectorModel()
    det = UVDetector(model, np.random.default_rng(5))
    readings = {}
    for name, t in (("off", t_off), ("on", t_on)):
        world.advance_to(t)
        _place_site(world, [41.0, 42.1, 30.0])
        readings[name] = [det.read(world) for _ in range(20)]
    on = readings["on"][0]
    (arc_c,) = [c for c in on.contributions if c.source == "arc"]
    pos, rot = _site(world)
    to_arc = world.data.geom_xpos[ent.geom_ids(hot_only=True)[0]] - pos
    d_arc = np.linalg.norm(to_arc)
    r = angular_response(np.array([math.acos(to_arc @ rot[:, 2] / d_arc)]), 30.0)[0]
    intensity = world.truth().distractors[0].uv_radiant_intensity_w_sr
    assert arc_c.irradiance_w_m2 == pytest.approx(r * intensity / d_arc**2, rel=1e-9)
    assert all(not x.contributions for x in readings["off"])
    assert np.mean([x.counts for x in readings["on"]]) > 5.0
    assert np.mean([x.counts for x in readings["off"]]) < 1.0
    assert all(x.detected for x in readings["on"])


def test_glint_appears_only_near_the_mirror_geometry():
    """Sun at the zenith: a pond seen from straight above mirrors rho E_sun into the sensor
    (the whole Gaussian lobe, 3 deg wide, lies on the pond: tolerance 5 %). From 10 m to the
    side the pond's nearest edge is 7.6 deg off the mirror direction: under 1 % of that. Seen
    at 45 deg (15 lobe widths) it sends nothing, though it fills the view."""
    pond = DistractorConfig("pond", "sun_glint_water", (41.0, 41.0))
    world = _world([], [pond], sun=SunConfig(elevation_deg=90.0))
    model = UVDetectorModel(n_rays=8000)
    top = world.distractors[0].geom_ids(hot_only=True)[0]
    z_top = world.data.geom_xpos[top][2] + world.model.geom_size[top][1]
    _place_site(world, [41.0, 41.0, z_top + 30.0])
    glint = uv_irradiance(world, "marvin", model)
    (c,) = glint.contributions
    assert c.source == "glint"
    rho = world.truth().distractors[0].uv_specular_reflectance
    assert c.irradiance_w_m2 == pytest.approx(rho * model.sun_band_irradiance_w_m2, rel=0.05)
    _place_site(world, [41.0 + 10.0, 41.0, z_top + 30.0])
    off = uv_irradiance(world, "marvin", model).irradiance_w_m2
    assert 0.0 < off < 1e-2 * c.irradiance_w_m2
    oblique = _world([], [pond], sun=SunConfig(elevation_deg=90.0), pitch_deg=45.0)
    _place_site(oblique, [41.0 - 12.0, 41.0, z_top + 12.0])
    pos, rot = _site(oblique)
    to_pond = rot.T @ (oblique.data.geom_xpos[top] - pos)
    assert np.degrees(np.arccos(to_pond[2] / np.linalg.norm(to_pond))) < 2.0  # in view
    assert uv_irradiance(oblique, "marvin", model).irradiance_w_m2 == 0.0


def test_the_sun_in_the_field_of_view_adds_its_band_irradiance():
    sun = SunConfig(azimuth_deg=90.0, elevation_deg=20.0)  # due east, 20 deg up
    world = _world([], sun=sun, pitch_deg=110.0)  # boresight east, 20 deg above the horizon
    world.place_vehicle("marvin", np.array([20.0, 41.0, 10.0]), 0.0)
    irr = uv_irradiance(world, "marvin", UVDetectorModel())
    (c,) = irr.contributions
    assert c.source == "sun"
    assert c.off_axis_deg < 1.0
    assert c.irradiance_w_m2 == pytest.approx(2e-3, rel=0.01)


# --------------------------------------------------------------------------------- the tube
def test_count_mean_and_variance_match_the_dead_time_model():
    """n = 50 counts/s, tau = 10 ms, 10 s windows, 3 000 readings.

    Mean within 4 standard errors (m T: exact for the stationary train); variance within 4
    standard errors of a sample variance (sqrt(2 / (N - 1)) relative) of the renewal value
    n T / (1 + n tau)^3, well below Poisson's m T (Fano 0.44): two-sided confidence 99.99 %.
    """
    rng = np.random.default_rng(11)
    n, tau, t = 50.0, 0.01, 10.0
    counts = np.array([simulate_pulse_times(n, tau, t, rng).size for _ in range(3000)])
    mom = count_moments(n, tau, t)
    assert mom["mean"] == pytest.approx(observed_rate_cps(n, tau) * t)
    se_mean = math.sqrt(mom["variance"] / counts.size)
    assert abs(counts.mean() - mom["mean"]) < 4.0 * se_mean
    var = counts.var(ddof=1)
    assert abs(var / mom["variance"] - 1.0) < 4.0 * math.sqrt(2.0 / (counts.size - 1))
    assert var < 0.6 * mom["poisson_variance"]
    assert mom["fano"] == pytest.approx(1.0 / 1.5**2)


def test_pulse_train_respects_the_dead_time():
    t = simulate_pulse_times(500.0, 0.01, 5.0, np.random.default_rng(2))
    assert np.all(np.diff(t) >= 0.01 - 1e-12)
    assert np.all((t >= 0.0) & (t < 5.0))
    assert t.size / 5.0 == pytest.approx(observed_rate_cps(500.0, 0.01), rel=0.05)


def test_background_alone_counts_about_ten_per_minute():
    """400 one-minute readings without UV: mean within 4 standard errors of 10 per minute
    (the dead time changes it by 0.2 %)."""
    model = UVDetectorModel(integration_s=60.0, gate_s=1.0)
    rng = np.random.default_rng(3)
    counts = np.array([read_tube(0.0, model, rng).counts for _ in range(400)])
    m = observed_rate_cps(10.0 / 60.0, model.dead_time_s) * 60.0
    assert abs(counts.mean() - m) < 4.0 * math.sqrt(m / counts.size)
    assert m == pytest.approx(10.0, rel=0.002)


def test_gate_counts_and_the_decision():
    gates = gate_counts(np.array([0.1, 0.2, 1.5, 2.1, 2.2, 2.3]), 3.0, 1.0)
    assert gates.tolist() == [2, 1, 3]
    model = UVDetectorModel(integration_s=3.0, gate_s=1.0, threshold_counts=3)
    assert model.n_gates == 3


def test_detection_probability_is_exact_for_one_gate():
    """Simulated against analytic P(>= k pulses in a gate), 4 000 gates each: within 4
    binomial standard errors (99.99 %)."""
    rng = np.random.default_rng(4)
    for n in (1.0, 3.0, 8.0):
        p = gate_detection_probability(n, 3, 1.0, 0.01)
        sim = np.mean(
            [
                gate_counts(simulate_pulse_times(n, 0.01, 1.0, rng), 1.0, 1.0)[0] >= 3
                for _ in range(4000)
            ]
        )
        assert abs(sim - p) < 4.0 * math.sqrt(p * (1 - p) / 4000) + 1e-9
    # no dead time: the Poisson tail
    lam = 2.0
    poisson = 1.0 - math.exp(-lam) * (1.0 + lam + lam**2 / 2.0)
    assert gate_detection_probability(lam, 3, 1.0, 0.0) == pytest.approx(poisson, rel=1e-12)


def test_decision_rates_fall_with_range_and_background_false_alarms_are_rare():
    """A 1.5 m fire from 30 to 140 m straight above (mount range 150 m): P_D from 1 000
    readings per height, against the analytic value (4 binomial standard errors), falling
    with range; the background alone alarms in < 0.2 % of the readings at the default
    threshold (3 pulses in 1 s). Flames aimed at, so that the fan's spacing (0.9 deg at 2 000
    rays) plays no part."""
    world = _world([FireConfig("f", _CENTRE, 1.5, smoke_puffs=0)])
    model = UVDetectorModel(flame_sampling="aimed")
    rng = np.random.default_rng(6)
    p_d = []
    for h in (30.0, 60.0, 100.0, 140.0):
        _above_fire(world, h)
        e = UVDetector(model, rng).irradiance(world).irradiance_w_m2
        resolved = model.with_mount(world.uv_mount("marvin"))
        sim = np.mean([read_tube(e, resolved, rng).detected for _ in range(1000)])
        p = detection_probability(e, resolved)
        assert abs(sim - p) < 4.0 * math.sqrt(max(p * (1 - p), 1e-4) / 1000)
        p_d.append(p)
    # the default sensitivity puts the 95 % frame-level P_D of Table 1 over the reference set
    # (15-60 m): certain at 30 m, a coin flip beyond 60 m, rare beyond 100 m
    assert p_d[0] > 0.999 and 0.5 < p_d[1] < 0.9
    assert p_d[0] >= p_d[1] >= p_d[2] >= p_d[3]
    assert p_d[3] < 0.3
    p_f = detection_probability(0.0, model)
    assert p_f < 2e-3
    alarms = np.mean([read_tube(0.0, model, rng).detected for _ in range(5000)])
    assert alarms <= p_f + 4.0 * math.sqrt(p_f / 5000)


def test_readings_are_deterministic_per_seed(nadir_world):
    world = nadir_world
    _above_fire(world, 45.0)
    a = UVDetector(UVDetectorModel(), np.random.default_rng(9))
    b = UVDetector(UVDetectorModel(), np.random.default_rng(9))
    c = UVDetector(UVDetectorModel(), np.random.default_rng(10))
    ra = [a.read(world) for _ in range(10)]
    rb = [b.read(world) for _ in range(10)]
    rc = [c.read(world) for _ in range(10)]
    assert ra == rb
    assert [r.counts for r in ra] != [r.counts for r in rc]
    assert ra[0].irradiance_w_m2 == rc[0].irradiance_w_m2  # the ray cast has no noise
    assert ra[0].rate_cps == pytest.approx(
        true_rate_cps(ra[0].irradiance_w_m2, a.model.sensitivity_cps_per_w_m2, 10.0)
    )
    other = _world([FireConfig("f", _CENTRE, 2.0, smoke_puffs=0)])  # tables follow the world
    _above_fire(other, 45.0)
    assert a.read(other).irradiance_w_m2 != ra[0].irradiance_w_m2
    assert a.read(world).irradiance_w_m2 == ra[0].irradiance_w_m2


def test_a_reading_among_every_kind_of_source():
    """2 000 rays in a small world with terrain, a fire, a pond, an arc and a house: the
    reading is finite and positive, and repeats exactly (the ray cast has no noise). Its
    speed is a benchmark figure (``firebench bench sensors``: ``uv_ms``, bar 5 ms)."""
    world = _world(
        [FireConfig("f", _CENTRE, 1.5)],
        [
            DistractorConfig("arc", "electric_arc", (30.0, 45.0)),
            DistractorConfig("pond", "sun_glint_water", (52.0, 36.0)),
            DistractorConfig("house", "hot_roof", (28.0, 28.0)),
        ],
    )
    _place_site(world, [40.5, 41.0, 35.0])
    det = UVDetector(UVDetectorModel(n_rays=2000), np.random.default_rng(0))
    first = det.read(world).irradiance_w_m2
    assert np.isfinite(first) and first > 0.0
    assert det.read(world).irradiance_w_m2 == first
