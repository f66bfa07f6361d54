"""The composed world: determinism, validation before building, ground truth, flight, views."""

import math

import mujoco
import numpy as np
import pytest

from scenes import (
    CameraIntrinsics,
    ClutterConfig,
    DistractorConfig,
    FireConfig,
    PayloadConfig,
    SceneRenderer,
    Terrain,
    TerrainError,
    VehicleConfig,
    WorldConfig,
    WorldError,
    build_world,
    fractal_terrain,
    lawnmower,
)
from scenes.landcover import LandCover, LandCoverClass, LandCoverError
from scenes.world import level_water

_SMALL_PX = (160, 120)


def _terrain(seed=0, n=61, res=2.0):
    return fractal_terrain((n, n), res, 12.0, 0.3, np.random.default_rng(seed))


def _config(seed=0, **kw):
    payload = PayloadConfig(visual=CameraIntrinsics.from_hfov(60.0, *_SMALL_PX))
    base = dict(
        terrain=_terrain(seed),
        fires=(FireConfig("f0", (60.0, 60.0), 1.5), FireConfig("f1", (30.0, 80.0), 1.0)),
        distractors=(
            DistractorConfig("rock", "hot_rock", (80.0, 40.0)),
            DistractorConfig("roof", "red_roof", (40.0, 30.0)),
        ),
        vehicles=(
            VehicleConfig("marvin", "marvin", (50.0, 50.0, 40.0)),
            VehicleConfig("heliv", "heliv", (70.0, 70.0, 60.0), payload=payload),
        ),
        clutter=ClutterConfig(max_instances=60, buildings=1, road_vehicles=1),
        offscreen_px=_SMALL_PX,
    )
    base.update(kw)
    return WorldConfig(**base)


@pytest.fixture(scope="module")
def world():
    return build_world(_config(), np.random.default_rng(5))


def test_same_seed_same_world_and_trajectory():
    a = build_world(_config(), np.random.default_rng(11))
    b = build_world(_config(), np.random.default_rng(11))
    c = build_world(_config(), np.random.default_rng(12))
    for name in ("geom_pos", "geom_size", "geom_rgba", "hfield_data", "tex_data"):
        np.testing.assert_array_equal(getattr(a.model, name), getattr(b.model, name))
    assert a.model.ngeom == b.model.ngeom
    assert not (
        a.model.ngeom == c.model.ngeom and np.array_equal(a.model.geom_pos, c.model.geom_pos)
    )
    for w in (a, b):
        w.set_trajectory(
            "marvin",
            lawnmower(
                (30, 90, 30, 90), spacing_m=20, altitude_m=30, speed_m_s=5, terrain=w.terrain
            ),
        )
        w.advance_to(3.0)
    ta, tb = a.truth(), b.truth()
    for va, vb in zip(ta.vehicles, tb.vehicles, strict=True):
        np.testing.assert_array_equal(va.position_m, vb.position_m)
    ea, eb = a.sensor_pose_estimate("marvin", "uv"), b.sensor_pose_estimate("marvin", "uv")
    np.testing.assert_array_equal(ea.position_m, eb.position_m)


def test_every_geom_is_labelled(world):
    cats = {world.geom_label(g)[0] for g in range(world.model.ngeom)}
    assert "other" not in cats
    assert {"terrain", "vegetation", "flame", "smoke", "distractor", "helicopter"} <= cats
    assert world.geom_label(world.fires[0].geom_ids("core")[0]) == ("flame", "f0")
    mask = world.category_mask(np.array([[-1, world.fires[0].geom_ids("smoke")[0]]]), "smoke")
    assert mask.tolist() == [[False, True]]


def test_rendered_terrain_is_the_fusers_dem(world):
    """Ray casts onto the heightfield land on World.terrain (what the fuser is given)."""
    m, d = world.model, world.data
    hf = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "terrain")
    rng = np.random.default_rng(0)
    x0, x1, y0, y1 = world.terrain.extent_m
    xy = rng.uniform([x0 + 2, y0 + 2], [x1 - 2, y1 - 2], (200, 2))
    hits = []
    for x, y in xy:
        dist = mujoco.mj_rayHfield(m, d, hf, np.array([x, y, 500.0]), np.array([0, 0, -1.0]))
        hits.append(500.0 - dist)
    err = np.abs(np.array(hits) - world.terrain.elevation_at(xy))
    assert err.max() <= world.terrain.triangulation_error_bound_m() + 1e-3


def test_water_is_level_and_only_water_moves():
    terrain = _terrain(3)
    classes = np.zeros(terrain.shape, np.uint8)
    classes[10:20, 10:25] = LandCoverClass.WATER
    cover = LandCover(classes, terrain.resolution_m, terrain.origin_m)
    leveled = level_water(terrain, cover)
    lake = leveled.elevation_m[10:20, 10:25]
    assert np.ptp(lake) == 0.0
    assert lake[0, 0] == pytest.approx(np.median(terrain.elevation_m[10:20, 10:25]))
    dry = classes != LandCoverClass.WATER
    np.testing.assert_array_equal(leveled.elevation_m[dry], terrain.elevation_m[dry])


def test_clutter_stands_on_the_ground_and_keeps_clear_of_fires(world):
    m = world.model
    names = [m.geom(g).name for g in range(m.ngeom) if world.geom_label(g)[0] == "vegetation"]
    assert names, "a 120 m field with default densities has vegetation"
    fire_xy = np.array([f.config.centre_xy_m for f in world.fires])
    lowest: dict[str, np.ndarray] = {}  # instance name prefix -> its lowest vertex (world)
    for g in range(m.ngeom):
        if world.geom_label(g)[0] != "vegetation":
            continue
        mesh = m.geom_dataid[g]
        v0, nv = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
        rot = world.data.geom_xmat[g].reshape(3, 3)
        pts = m.mesh_vert[v0 : v0 + nv] @ rot.T + world.data.geom_xpos[g]
        low = pts[np.argmin(pts[:, 2])]
        key = m.geom(g).name.split("_")[0]  # "veg0042"
        if key not in lowest or low[2] < lowest[key][2]:
            lowest[key] = low
    for base in lowest.values():
        ground = float(world.terrain.elevation_at(base[None, :2])[0])
        assert abs(base[2] - ground) < 1.0  # sunk 0.1 m into the ground, on slopes up to ~1 m
        assert np.min(np.hypot(*(fire_xy - base[:2]).T)) > 2.0


def test_bad_input_is_refused_before_anything_is_built():
    t = _terrain()
    with pytest.raises(WorldError, match=r"fires\[0\] \('far'\)\.centre_xy_m"):
        build_world(_config(fires=(FireConfig("far", (500.0, 60.0)),)), np.random.default_rng(0))
    with pytest.raises(WorldError, match=r"distractors\[0\] \('x'\)\.xy_m"):
        build_world(
            _config(distractors=(DistractorConfig("x", "hot_rock", (-50.0, 1.0)),)),
            np.random.default_rng(0),
        )
    with pytest.raises(WorldError, match=r"vehicles\[0\] \('m'\)\.start_m"):
        build_world(
            _config(vehicles=(VehicleConfig("m", "marvin", (10.0, 900.0, 30.0)),)),
            np.random.default_rng(0),
        )
    with pytest.raises(WorldError, match="unknown 'blimp'"):
        build_world(
            _config(vehicles=(VehicleConfig("b", "blimp", (10.0, 10.0, 30.0)),)),
            np.random.default_rng(0),
        )
    with pytest.raises(WorldError, match="land_cover: extent"):
        cover = LandCover(np.zeros((10, 10), np.uint8), 2.0)
        build_world(_config(land_cover=cover), np.random.default_rng(0))
    water = LandCover(np.full(t.shape, LandCoverClass.WATER, np.uint8), 2.0)
    with pytest.raises(WorldError, match=r"fires\[0\] \('wet'\).*lies on water"):
        build_world(
            _config(land_cover=water, fires=(FireConfig("wet", (60.0, 60.0), spread=True),)),
            np.random.default_rng(0),
        )
    with pytest.raises(LandCoverError, match="9"):
        LandCover(np.full((4, 4), 9, np.uint8), 2.0)
    with pytest.raises(TerrainError, match="non-finite"):
        Terrain(np.full((4, 4), np.nan), 2.0)


def test_truth_on_the_fusers_grid(world):
    from fusion import GridGeometry

    x0, x1, y0, y1 = world.terrain.extent_m
    grid = GridGeometry.flat((x0, y0), 1.0, (int(y1 - y0), int(x1 - x0)))
    world.check_grid(grid.origin_m, grid.resolution_m, grid.shape)
    footprint = world.burning_footprint(grid)
    truths = {f.fire_id: f for f in world.truth().fires}
    # static fires: disks of 1.5 m and 1 m; the footprint holds their areas on the 1 m grid
    assert footprint.sum() == pytest.approx(math.pi * (1.5**2 + 1.0**2) / 4.0, rel=0.05)
    assert footprint.max() <= 1.0
    np.testing.assert_allclose(truths["f0"].centre_m[:2], (60.0, 60.0), atol=0.05)
    assert truths["f0"].centre_m[2] == pytest.approx(
        float(world.terrain.elevation_at(np.array([[60.0, 60.0]]))[0])
    )
    assert world.uv_mount("marvin").aperture_x_deg == 40.0
    with pytest.raises(WorldError, match="no UV sensor"):
        world.uv_mount("heliv")


def test_fuser_grid_must_lie_on_the_terrain(world):
    x0, x1, y0, y1 = world.terrain.extent_m
    world.check_grid((x0, y0), 1.0, (int(y1 - y0), int(x1 - x0)))
    with pytest.raises(WorldError, match="reaches beyond the terrain"):
        world.check_grid((x0, y0), 1.0, (int(y1 - y0) + 5, int(x1 - x0)))
    with pytest.raises(WorldError, match=r"resolution 1.5 m does not nest with the DEM .* 2 m"):
        world.check_grid((x0, y0), 1.5, (10, 10))
    with pytest.raises(WorldError, match="off the 1 m lattice"):
        world.check_grid((x0 + 0.25, y0), 1.0, (10, 10))
    world.check_grid((x0 + 4.0, y0 + 2.0), 4.0, (10, 10))  # coarser grids nest too


def test_waypoints_off_the_terrain_are_refused(world):
    from scenes import waypoint_trajectory

    off = waypoint_trajectory(
        np.array([[60.0, 60.0], [200.0, 60.0]]), speed_m_s=5.0, altitude_m=30.0
    )
    with pytest.raises(WorldError, match=r"trajectory of 'marvin': at t = .* outside the terrain"):
        world.set_trajectory("marvin", off)
    with pytest.raises(WorldError, match="not over the terrain"):
        world.place_vehicle("marvin", np.array([-30.0, 10.0, 40.0]), 0.0)


def test_world_render_hides_own_body_and_checks_the_size(gl_backend, world):
    world.place_vehicle("heliv", np.array([70.0, 70.0, 45.0]), 0.0)
    world.place_vehicle("marvin", np.array([85.0, 70.0, 42.0]), 0.0)
    world.point_gimbal("heliv", np.array([85.0, 70.0, 42.0]))
    world.advance_to(world.time_s + 2.0)
    with SceneRenderer(world.model, *_SMALL_PX) as r:
        frame = world.render(r, "heliv", "visual", depth=True, segmentation=True)
    seen = {world.geom_label(int(g))[1] for g in np.unique(frame.geom_id) if g >= 0}
    assert "marvin" in seen and "heliv" not in seen
    fuselage = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_GEOM, "marvin/fuselage")
    assert np.median(frame.depth_m[frame.geom_id == fuselage]) == pytest.approx(15.0, abs=1.5)
    with SceneRenderer(world.model, 80, 60) as r, pytest.raises(WorldError, match="80x60"):
        world.render(r, "heliv", "visual")


def test_lawnmower_flight_tracks_and_wobbles_in_turbulence():
    w = build_world(_config(), np.random.default_rng(2))
    traj = lawnmower((30, 90, 30, 90), spacing_m=20, altitude_m=30, speed_m_s=5, terrain=w.terrain)
    heli = w.vehicles["marvin"]
    heli.set_state(w.data, traj.start.position_m, traj.start.yaw_rad)
    w.set_trajectory("marvin", traj)
    errors, tilts = [], []
    for k in range(1, 121):
        w.advance_to(0.25 * k)
        ref = traj.sample(w.time_s).position_m
        errors.append(np.linalg.norm(heli.position_m(w.data) - ref))
        r = heli.rotation(w.data)
        tilts.append(math.degrees(math.acos(np.clip(r[2, 2], -1, 1))))
    assert max(errors) < 1.5
    assert np.std(tilts) > 0.2  # the pose wobbles with manoeuvres and gusts


def test_sensor_estimate_carries_the_body_error_through_the_lever_arm(world):
    """Sensor error = J(body error): dt_s = dt + dtheta x (R b), dtheta_s = dtheta."""
    world.point_gimbal("heliv", np.array([60.0, 60.0, 0.0]))
    world.advance_to(world.time_s + 1.0)
    heli = world.vehicles["heliv"]
    true = world.sensor_pose_true("heliv", "visual")
    est = world.sensor_pose_estimate("heliv", "visual")
    body_est = world.navigation_estimate("heliv")
    dt = heli.position_m(world.data) - body_est.position_m
    lever = true.position_m - heli.position_m(world.data)
    dr = heli.rotation(world.data) @ body_est.rotation.T
    dtheta = 0.5 * np.array([dr[2, 1] - dr[1, 2], dr[0, 2] - dr[2, 0], dr[1, 0] - dr[0, 1]])
    sensor_dt = true.position_m - est.position_m
    np.testing.assert_allclose(sensor_dt, dt + np.cross(dtheta, lever), atol=1e-3)
    np.testing.assert_allclose(true.rotation @ est.rotation.T, dr, atol=1e-9)
    c = est.covariance
    np.testing.assert_allclose(c, c.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(c) > 0)
    assert c[0, 0] > body_est.covariance[0, 0] or c[1, 1] > body_est.covariance[1, 1]


@pytest.mark.parametrize("altitude_m", [40.0, 120.0])
def test_ground_texture_is_not_a_flat_colour_from_altitude(gl_backend, altitude_m):
    w = build_world(
        _config(
            terrain=_terrain(n=121),
            fires=(),
            distractors=(),
            clutter=ClutterConfig(density_scale=0.0, buildings=0, road_vehicles=0),
        ),
        np.random.default_rng(4),
    )
    heli = w.vehicles["heliv"]
    target = np.array([120.0, 120.0, float(w.terrain.elevation_at(np.array([[120.0, 120.0]]))[0])])
    heli.set_state(w.data, target + np.array([0.5, 0.0, altitude_m]), 0.0)
    w.set_trajectory("heliv", None)
    w.point_gimbal("heliv", target)
    w.advance_to(3.0)
    with SceneRenderer(w.model, *_SMALL_PX) as r:
        frame = r.render(
            w.data,
            w.camera_id("heliv", "visual"),
            segmentation=True,
            hidden_geoms=heli.body_geom_ids(),
        )
    ground = w.category_mask(frame.geom_id, "terrain")
    assert ground.mean() > 0.9
    grey = frame.rgb.astype(float).mean(axis=2)
    # local contrast: std of 8x8 blocks of ground pixels, median over blocks
    h, wd = grey.shape
    blocks = grey[: h // 8 * 8, : wd // 8 * 8].reshape(h // 8, 8, wd // 8, 8).std(axis=(1, 3))
    assert np.median(blocks) > 2.0
    assert grey.std() > 6.0


def test_camera_angular_velocity_is_in_the_cameras_axes(world):
    world.place_vehicle("heliv", np.array([60.0, 60.0, 40.0]), 0.0)
    world.point_gimbal("heliv", np.array([60.0, 90.0, 0.0]))
    world.advance_to(world.time_s + 4.0)
    still = world.camera_angular_velocity("heliv", "visual")
    assert np.linalg.norm(still) < 0.05  # hovering, pointed: (nearly) at rest
    # slew the gimbal to a target elsewhere: the camera turns, and the rate reported is the
    # carrying body's, in the camera's own frame
    world.point_gimbal("heliv", np.array([90.0, 60.0, 0.0]))
    world.advance_to(world.time_s + 0.15)
    w = world.camera_angular_velocity("heliv", "visual")
    rot = world.sensor_pose_true("heliv", "visual").rotation
    cam = world.camera_id("heliv", "visual")
    body = int(world.model.cam_bodyid[cam])
    assert rot @ w == pytest.approx(world.data.cvel[body][:3], abs=1e-9)
    assert np.linalg.norm(w) > 0.1
