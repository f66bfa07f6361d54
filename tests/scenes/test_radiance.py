"""The visual radiance pass: sky pixels are the sky, shade is sky light alone, a ridge and an
object cast their analytic shadows, far ground fades to the airlight, flames are orange."""

import math

import numpy as np
import pytest

from scenes import (
    CameraIntrinsics,
    ClutterConfig,
    DistractorConfig,
    FireConfig,
    PayloadConfig,
    SceneRenderer,
    SunConfig,
    Terrain,
    VehicleConfig,
    WorldConfig,
    build_world,
)
from scenes.landcover import LandCover, LandCoverClass
from scenes.radiance import AtmosphereConfig, RadianceRenderer
from sensors.colour import NIKON_D5100

_PX = (160, 120)
SUN = SunConfig(azimuth_deg=180.0, elevation_deg=40.0)  # from the south


def _world(elevation=None, fires=(), distractors=(), land_cover=None, **kw):
    n = 101
    z = np.zeros((n, n)) if elevation is None else elevation
    ter = Terrain(z, 2.0)
    cover = land_cover or LandCover(np.full((n, n), LandCoverClass.GRASS, np.uint8), 2.0)
    payload = PayloadConfig(visual=CameraIntrinsics.from_hfov(60.0, *_PX))
    cfg = WorldConfig(
        terrain=ter,
        land_cover=cover,
        fires=fires,
        distractors=distractors,
        vehicles=(VehicleConfig("heliv", "heliv", (100.0, 60.0, 30.0), payload=payload),),
        clutter=ClutterConfig(density_scale=0.0, buildings=0, road_vehicles=0),
        sun=SUN,
        offscreen_px=_PX,
        **kw,
    )
    return build_world(cfg, np.random.default_rng(3))


def _look(world, at, frm):
    world.place_vehicle("heliv", np.asarray(frm, float), 0.0)
    world.point_gimbal("heliv", np.asarray(at, float))
    world.advance_to(world.time_s + 3.0)


@pytest.fixture(scope="module")
def flat(gl_backend):
    return _world()


def test_sky_pixels_are_the_sky_model(flat):
    _look(flat, (100.0, 190.0, 25.0), (100.0, 40.0, 20.0))  # towards the horizon
    rr = RadianceRenderer(flat, NIKON_D5100, rng=np.random.default_rng(0))
    with SceneRenderer(flat.model, *_PX) as r:
        f = rr.render(r, "heliv", "visual")
    sky = f.geom_id < 0
    assert 0.1 < sky.mean() < 0.9
    pose = flat.sensor_pose_true("heliv", "visual")
    from scenes.cameras import world_rays

    d = world_rays(flat.camera_intrinsics("heliv", "visual"), pose.rotation)[sky]
    want = rr.sky.raw(d)
    assert f.radiance[sky] == pytest.approx(want, rel=0.02, abs=1e-4)  # a 0.5-degree table


def test_level_ground_in_sun_and_in_shade(flat):
    # Level ground reads rho (sin h + S) in the sun and rho S in full shade (S: the sky's
    # reading on a level white), so pixel by pixel the ratio is S / (sin h + S). Rendered once
    # as baked and once with the sun's visibility zeroed everywhere; clear air (no haze).
    rr = RadianceRenderer(
        flat,
        NIKON_D5100,
        AtmosphereConfig(visibility_m=1e12),
        rng=np.random.default_rng(0),
        method="numpy",  # edits the baked raster between frames (the shader caches it)
    )
    _look(flat, (100.0, 100.0, 0.0), (100.0, 100.0, 60.0))
    with SceneRenderer(flat.model, *_PX) as r:
        sunlit = rr.render(r, "heliv", "visual").radiance
        rr._shadow_geo[3][:] = 0.0
        shaded = rr.render(r, "heliv", "visual").radiance
    s = rr._sky_level
    want = s / (math.sin(math.radians(40.0)) + s)
    ratio = shaded.reshape(-1, 3) / sunlit.reshape(-1, 3)
    assert np.all(sunlit > 0)
    assert ratio == pytest.approx(np.broadcast_to(want, ratio.shape), rel=1e-4)
    # and grass in the sun is the grass albedo under a sun 40 degrees up, sky light included
    g = sunlit[..., 1].mean()
    assert 0.1 * (math.sin(math.radians(40.0)) + s[1]) < g < 0.2


def test_ground_albedo_is_the_texture_mujoco_maps_onto_the_heightfield(flat):
    # Reference: MuJoCo's own unlit render of the ground texture (every light a pure ambient
    # of 1), decoded from sRGB; the pass samples the texture at each pixel's world point
    # instead. A nadir view 20 m up (2.5 cm pixels, 0.2 m texels: level 0 of the pyramid).

    from scenes.cameras import world_rays
    from scenes.landcover import TEXTURE_EXPOSURE

    rr = RadianceRenderer(flat, NIKON_D5100, rng=np.random.default_rng(0), method="numpy")
    rr._detail_octaves = 0  # the texture alone (the detail below its base level is tested apart)
    _look(flat, (100.0, 100.0, 0.0), (100.0, 100.0, 20.0))
    m = flat.model
    saved = (m.light_ambient.copy(), m.light_diffuse.copy(), m.light_specular.copy())
    m.light_ambient[:], m.light_diffuse[:], m.light_specular[:] = 1.0, 0.0, 0.0
    try:
        with SceneRenderer(m, *_PX) as r:
            cam = flat.camera_id("heliv", "visual")
            frame = r.render(flat.data, cam, rgb=True, depth=True)
    finally:
        m.light_ambient[:], m.light_diffuse[:], m.light_specular[:] = saved
    c = frame.rgb.astype(np.float64) / 255.0
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4) / TEXTURE_EXPOSURE
    k = flat.camera_intrinsics("heliv", "visual")
    pose = flat.sensor_pose_true("heliv", "visual")
    d = world_rays(k, pose.rotation).reshape(-1, 3).astype(np.float64)
    rng_m = frame.depth_m.reshape(-1) / (d @ pose.rotation[:, 2])
    p = pose.position_m + d * rng_m[:, None]
    up = np.tile([0.0, 0.0, 1.0], (p.shape[0], 1))
    got = rr._ground_albedo(p, rng_m, up, d, k.fx_px).reshape(lin.shape)
    rel = np.abs(got - lin) / lin
    assert np.median(rel) < 0.02  # 8-bit codes and two samplers' rounding
    assert np.percentile(rel, 95) < 0.06
    # a wrong orientation (flipped rows) would decorrelate the texture's detail
    detail = lin[..., 1] - lin[..., 1].mean()
    assert np.corrcoef(detail.ravel(), got[..., 1].ravel())[0, 1] > 0.95
    assert np.corrcoef(detail[::-1].ravel(), got[..., 1].ravel())[0, 1] < 0.5


def test_a_ridge_shades_the_ground_behind_it_for_its_analytic_length(gl_backend):
    # A 10 m step between the DEM rows at y = 99 m (high, south) and 101 m (low, north) with
    # the sun in the south at 40 degrees: the low ground north of the top edge lies in its
    # shadow for 10 / tan(40 deg) = 11.9 m (the samples are 2 m apart).
    n = 101
    z = np.zeros((n, n))
    z[: n // 2, :] = 10.0  # rows are south to north: the south half is high
    world = _world(elevation=z)
    rr = RadianceRenderer(world, NIKON_D5100, rng=np.random.default_rng(0))
    lit = rr._shadow  # DEM samples at (c + 0.5) * 2 m
    col = lit[:, 50]
    ys = (np.arange(n) + 0.5) * 2.0
    edge, foot = ys[n // 2 - 1], ys[n // 2]
    length = 10.0 / math.tan(math.radians(40.0))
    shaded = ys[col < 0.5]
    assert shaded.min() == foot
    assert edge + length - 2.0 < shaded.max() <= edge + length
    assert np.all(col[ys > edge + length] == 1.0)
    assert np.all(col[ys <= edge] == 1.0)


def test_an_object_casts_its_shadow_away_from_the_sun(gl_backend):
    world = _world(distractors=(DistractorConfig("roof", "red_roof", (100.0, 100.0)),))
    rr = RadianceRenderer(world, NIKON_D5100, rng=np.random.default_rng(0))
    x0, y0, sres, shade = rr._shadow_geo

    def at(x, y):
        return shade[int((y - y0) / sres), int((x - x0) / sres)]

    from scenes.radiance import _geom_points

    ids = world.distractors[0].geom_ids()
    top = max(float(_geom_points(world.model, world.data, int(g))[:, 2].max()) for g in ids)
    reach = top / math.tan(math.radians(40.0))
    half = max(
        float(np.abs(_geom_points(world.model, world.data, int(g))[:, 1] - 100.0).max())
        for g in ids
    )
    # the sun is due south: the shadow falls north of the object, up to `reach` past its top
    assert at(100.0, 100.0 + half + 0.5 * reach) == 0.0
    assert at(100.0, 100.0 + half + reach + 1.5) == 1.0
    assert at(100.0, 100.0 - half - 1.5) == 1.0


def test_far_ground_fades_to_the_airlight(gl_backend):
    world = _world(atmosphere=None) if False else _world()
    rr = RadianceRenderer(
        world, NIKON_D5100, AtmosphereConfig(visibility_m=30.0), rng=np.random.default_rng(0)
    )
    _look(world, (100.0, 190.0, 0.0), (100.0, 10.0, 15.0))
    with SceneRenderer(world.model, *_PX) as r:
        f = rr.render(r, "heliv", "visual")
    pose = world.sensor_pose_true("heliv", "visual")
    from scenes.cameras import back_project, world_rays

    p = back_project(
        f.depth_m, pose.rotation, pose.position_m, world.camera_intrinsics("heliv", "visual")
    )
    far = (f.geom_id >= 0) & (np.linalg.norm(p - pose.position_m, axis=-1) > 120.0)
    assert far.sum() > 100
    d = world_rays(world.camera_intrinsics("heliv", "visual"), pose.rotation)[far]
    d[:, 2] = 0.0
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    air = rr.sky.raw(np.concatenate([d[:, :2], np.zeros((d.shape[0], 1))], axis=1))
    # tau = exp(-3.912 * 120 / 30) < 1.6e-7: the ground is gone into the airlight
    assert f.radiance[far] == pytest.approx(air, rel=0.03, abs=1e-3)


def test_flames_are_orange_and_are_the_truth(gl_backend):
    world = _world(fires=(FireConfig("f", (100.0, 100.0), 2.0),))
    rr = RadianceRenderer(world, NIKON_D5100, rng=np.random.default_rng(4))
    _look(world, (100.0, 100.0, 1.0), (100.0, 80.0, 10.0))
    with SceneRenderer(world.model, *_PX) as r:
        frames = [rr.render(r, "heliv", "visual")]
        world.advance_to(world.time_s + 0.3)
        frames.append(rr.render(r, "heliv", "visual"))
    for f in frames:
        flame = f.flame_opacity > 0.5
        assert flame.sum() > 50
        assert np.array_equal(flame, f.fire_truth)
        rgb = f.radiance[flame].mean(axis=0)
        ground = f.radiance[(f.geom_id >= 0) & ~f.fire_truth].mean(axis=0)
        assert rgb[0] / rgb[1] > 2.0 > 1.2 > ground[0] / ground[1]
    assert not np.array_equal(frames[0].radiance, frames[1].radiance)  # flicker


def test_smoke_in_front_of_the_flames_hides_them_from_the_truth(gl_backend, monkeypatch):
    # Seen from downwind and above, the plume drifting towards the camera crosses the
    # flames: their visible opacity is their opacity times the smoke's transmittance, so
    # with the smoke it is nowhere larger and somewhere clearly smaller than without.
    world = _world(fires=(FireConfig("f", (100.0, 100.0), 2.0),), wind_m_s=(4.0, 0.0))
    rr = RadianceRenderer(world, NIKON_D5100, rng=np.random.default_rng(4), method="numpy")
    _look(world, (100.0, 100.0, 1.0), (115.0, 100.0, 10.0))
    with SceneRenderer(world.model, *_PX) as r:
        smoky = rr.render(r, "heliv", "visual")
        monkeypatch.setattr(RadianceRenderer, "_smoke_source", lambda self, fire: None)
        clear = rr.render(r, "heliv", "visual")
    assert clear.fire_truth.sum() > 50
    assert np.all(smoky.flame_opacity <= clear.flame_opacity + 1e-6)
    assert (clear.flame_opacity - smoky.flame_opacity).max() > 0.1
    assert smoky.fire_truth.sum() < clear.fire_truth.sum()
    assert not np.any(smoky.fire_truth & ~clear.fire_truth)


def test_same_seed_same_image(gl_backend):
    out = []
    for _ in range(2):
        world = _world(fires=(FireConfig("f", (100.0, 100.0), 2.0),))
        rr = RadianceRenderer(world, NIKON_D5100, rng=np.random.default_rng(4))
        _look(world, (100.0, 100.0, 1.0), (100.0, 80.0, 10.0))
        with SceneRenderer(world.model, *_PX) as r:
            out.append(rr.render(r, "heliv", "visual").radiance)
    np.testing.assert_array_equal(out[0], out[1])


def test_water_reflects_the_fresnel_share_of_the_sun(flat):
    # The sun's glint off Cox-Munk water, integrated over every view direction, returns the
    # Fresnel share of the sunlight falling on the level surface (pi sin h in the unit): the
    # glint model conserves energy (within 10 %: facets meet the sun at a spread of angles).
    from scenes.radiance import _fresnel

    assert _fresnel(1.0) == pytest.approx(((1.34 - 1) / (1.34 + 1)) ** 2)
    assert _fresnel(1e-6) == pytest.approx(1.0, abs=1e-3)
    rr = RadianceRenderer(flat, NIKON_D5100, rng=np.random.default_rng(0))
    rr._sky_table[:] = 0.0  # the glint alone
    n = 300
    th = (np.arange(n) + 0.5) * (0.5 * math.pi / n)
    ph = (np.arange(4 * n) + 0.5) * (2 * math.pi / (4 * n))
    tt, pp = np.meshgrid(th, ph, indexing="ij")
    v = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], -1)
    dw = np.sin(tt) * (0.5 * math.pi / n) * (2 * math.pi / (4 * n))
    glint = rr._water_reflection(-v.reshape(-1, 3), np.ones(v.size // 3))[:, 0]
    exitance = float((glint * v.reshape(-1, 3)[:, 2] * dw.reshape(-1)).sum())
    h = math.radians(40.0)
    assert exitance / (math.pi * math.sin(h)) == pytest.approx(_fresnel(math.sin(h)), rel=0.1)
    # and its peak lies in the sun's vertical plane, about where the level mirror sends the
    # sun (a little lower: the 1 / cos(theta_v) of the radiance and Fresnel's rise favour
    # grazing views; measured elevation 35 degrees for a sun at 40)
    best = v.reshape(-1, 3)[np.argmax(glint)]
    assert abs(best[0]) < 0.02 and best[1] > 0.7
    assert math.degrees(math.asin(best[2])) == pytest.approx(40.0, abs=7.0)


def test_screen_rectangles_of_boxes():
    from scenes.radiance import _screen_rect

    k = CameraIntrinsics.from_hfov(60.0, *_PX)
    rot = np.eye(3)  # camera axes = world axes: looking along +z
    pos = np.zeros(3)
    # a box ahead projects inside the image, padded by 2 px
    r0, r1, c0, c1 = _screen_rect(
        np.array([-1.0, -1.0, 10.0]), np.array([1.0, 1.0, 12.0]), rot, pos, k
    )
    u = k.fx_px * 1.0 / 10.0
    assert c0 == pytest.approx(k.cx_px - u - 2, abs=1.01) and c1 == pytest.approx(
        k.cx_px + u + 3, abs=1.01
    )
    assert 0 <= r0 < r1 <= _PX[1]
    # wholly behind: nothing; straddling the camera's plane: the whole image; off to the side:
    # nothing
    assert (
        _screen_rect(np.array([-1.0, -1.0, -12.0]), np.array([1.0, 1.0, -10.0]), rot, pos, k)
        is None
    )
    assert _screen_rect(np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 5.0]), rot, pos, k) == (
        0,
        _PX[1],
        0,
        _PX[0],
    )
    assert (
        _screen_rect(np.array([100.0, -1.0, 10.0]), np.array([101.0, 1.0, 12.0]), rot, pos, k)
        is None
    )


def test_value_noise_has_unit_variance_and_interpolates_its_lattice():
    from scenes.radiance import value_noise

    rng = np.random.default_rng(5)
    x, y = rng.uniform(-500.0, 500.0, (2, 200_000))
    n = value_noise(x, y, 3).astype(np.float64)
    # 200 000 points over ~10^6 lattice cells: nearly independent; 5-sigma bounds
    assert abs(n.mean()) < 5 * 1.0 / math.sqrt(n.size)
    assert n.std() == pytest.approx(1.0, abs=0.02)
    # continuous: at lattice points it is the lattice value, and nearby it is close to it
    ix = np.arange(-5, 5, dtype=float)
    at = value_noise(ix, ix, 3)
    near = value_noise(ix + 1e-4, ix - 1e-4, 3)
    assert np.allclose(at, near, atol=1e-3)
    assert not np.allclose(value_noise(x[:100], y[:100], 4), n[:100])  # seeds differ


def test_ground_detail_has_a_one_over_f_squared_spectrum(flat):
    # Equal variance per octave is P(f) ~ f^-2 in two dimensions: the log factor sampled on a
    # fine grid (every octave resolved) has a radially averaged spectrum of slope 2 over the
    # octaves it spans, and its variance is octaves x sigma^2.
    from sensors.realism import spectrum_slope

    rr = RadianceRenderer(flat, NIKON_D5100, rng=np.random.default_rng(0), method="numpy")
    grass = int(LandCoverClass.GRASS)
    sigma = float(rr._detail_sigma[grass])
    assert 0.0 < sigma < 1.0
    step = 0.004  # m: below the finest octave's 1 cm
    n = 1024
    xs = 20.0 + step * np.arange(n)
    gx, gy = np.meshgrid(xs, xs)
    p = np.stack([gx.ravel(), gy.ravel(), np.zeros(n * n)], axis=1)
    foot = np.full(n * n, 1e-4)
    g = np.log(rr._ground_detail(p, foot, np.full(n * n, grass))).reshape(n, n)
    k = rr._detail_octaves
    assert g.var() == pytest.approx(k * sigma**2, rel=0.25)  # finite field: coarse octaves few
    # over the octaves the image holds well: 4 cycles to n/4 (spacings 1 m down to 1.6 cm)
    assert spectrum_slope(g) == pytest.approx(2.0, abs=0.35)


def test_detail_fades_below_the_pixel_footprint(flat):
    # octaves finer than the footprint are left out (they would alias), so a far view's
    # detail is weaker than a near one's, and none remains below the base level's texel
    rr = RadianceRenderer(flat, NIKON_D5100, rng=np.random.default_rng(0), method="numpy")
    grass = np.full(20_000, int(LandCoverClass.GRASS))
    p = np.stack([np.linspace(10, 150, 20_000), np.linspace(10, 90, 20_000), np.zeros(20_000)], 1)
    spread = []
    for foot_m in (0.01, 0.1, 2.0):
        g = np.log(rr._ground_detail(p, np.full(20_000, foot_m), grass))
        spread.append(g.std())
    assert spread[0] > spread[1] > 0.0
    assert spread[2] == 0.0
