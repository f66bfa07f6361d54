"""``firebench bench scenes``: cost of building, rendering and stepping the world (JSON).

The scene is the paper's field: 400 m x 400 m of seeded fractal terrain on a 2 m DEM
(201 x 201 heightfield vertices), a generated land cover with its texture, trees and shrubs
(capped at 300), three buildings, a road vehicle, 10 fires (half of them spreading) and 50
distractors of every kind, and the two helicopters (MARVIN with the UV sensor, HELIV with the
IR and visual cameras).

* ``compile_s``: :func:`scenes.build_world` from the configuration to a compiled model, land
  cover, texture and meshes included (median of ``repeats_compile`` builds); ``mj_compile_s``
  the ``MjSpec.compile`` part alone.
* ``render_fps_320x240``, ``render_fps_640x480``: RGB frames per second of one camera
  (HELIV's visual camera, intrinsics at that size) 70 m above the ground, looking at a fire
  120 m away (oblique: terrain to the horizon, vegetation and the fire in view), the
  helicopter's own body hidden; the median over ``repeats`` frames. The geoms in that view are
  reported (``view_geoms``) with the categories they belong to.
* ``depth_seg_ms_640x480``: RGB + depth + segmentation of the same view.
* ``step_rate_hz``: physics steps per second with the two helicopters flying under their
  tracking controllers in turbulence (Python control included); ``mj_step_hz`` the bare
  ``mj_step`` rate of the same model.
* ``marker_error_px_mean``, ``marker_error_px_max``: rendered marker centroids against the
  fuser's pinhole projection at 640 x 480 (bar 0.5 px).
* ``footprint_raster_ms_400``: :func:`scenes.fire_dynamics.rasterise_footprint` of a fire
  mask whose bounding box is the whole 400 x 400 grid, the worst case (best of 5; it runs
  for every fire at every grid snapshot; bar 50 ms).

Bars (issue: scenes): ``compile_s <= 5``, ``render_fps_640x480 >= 10``.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import replace

import mujoco
import numpy as np

from fusion.camera import PinholeCamera, project_points
from fusion.geometry import Pose, look_at
from scenes import (
    CameraIntrinsics,
    DistractorConfig,
    DistractorKind,
    FireConfig,
    PayloadConfig,
    SceneRenderer,
    VehicleConfig,
    WorldConfig,
    build_world,
    fractal_terrain,
    generate_ground,
    lawnmower,
    orbit,
    render_markers,
)
from scenes.landcover import SURFACES, LandCoverClass


def paper_field_config(
    seed: int = 0,
    *,
    n_fires: int = 10,
    n_distractors: int = 50,
    offscreen_px: tuple[int, int] = (640, 480),
) -> WorldConfig:
    """The benchmark's world: the paper's 400 m field with fires and distractors (seeded)."""
    rng = np.random.default_rng(seed)
    r_terrain, r_ground, r_place = rng.spawn(3)
    terrain = fractal_terrain((201, 201), 2.0, 18.0, 0.3, r_terrain, origin_m=(-1.0, -1.0))
    terrain, land_cover = generate_ground(terrain, r_ground)
    fuel = np.array([SURFACES[c].fuel_spread_factor for c in LandCoverClass])
    fires = []
    while len(fires) < n_fires:
        xy = r_place.uniform(30.0, 370.0, 2)
        if fuel[int(land_cover.class_at(xy))] > 0:
            fires.append(
                FireConfig(
                    f"fire{len(fires)}",
                    (float(xy[0]), float(xy[1])),
                    1.5,
                    spread=len(fires) % 2 == 1,
                )
            )
    kinds = list(DistractorKind)
    distractors = tuple(
        DistractorConfig(
            f"d{i:02d}",
            kinds[i % len(kinds)],
            tuple(float(v) for v in r_place.uniform(20.0, 380.0, 2)),
            yaw_deg=float(r_place.uniform(0.0, 360.0)),
        )
        for i in range(n_distractors)
    )
    w, h = offscreen_px
    payload = PayloadConfig(visual=CameraIntrinsics.from_hfov(60.0, w, h))
    return WorldConfig(
        terrain=terrain,
        land_cover=land_cover,
        fires=tuple(fires),
        distractors=distractors,
        vehicles=(
            VehicleConfig("marvin", "marvin", (100.0, 100.0, 60.0)),
            VehicleConfig("heliv", "heliv", (150.0, 150.0, 80.0), payload=payload),
        ),
        offscreen_px=offscreen_px,
    )


def _central_fire(world) -> FireConfig:
    """The fire closest to the middle of the field (views and orbits stay on the terrain)."""
    x0, x1, y0, y1 = world.terrain.extent_m
    mid = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])
    return min(
        (f.config for f in world.fires),
        key=lambda c: float(np.hypot(*(np.asarray(c.centre_xy_m) - mid))),
    )


def _median(values: list[float]) -> float:
    return float(statistics.median(values))


def _render_figures(config: WorldConfig, repeats: int) -> dict[str, object]:
    out: dict[str, object] = {}
    for w, h in ((320, 240), (640, 480)):
        payload = PayloadConfig(visual=CameraIntrinsics.from_hfov(60.0, w, h))
        vehicles = tuple(
            replace(v, payload=payload) if v.name == "heliv" else v for v in config.vehicles
        )
        world = build_world(replace(config, vehicles=vehicles), np.random.default_rng(1))
        fire = _central_fire(world)
        fz = float(world.terrain.elevation_at(np.asarray(fire.centre_xy_m)[None])[0])
        target = np.array([*fire.centre_xy_m, fz])
        start = target + np.array([-120.0 / math.sqrt(2), -120.0 / math.sqrt(2), 70.0])
        yaw = math.atan2(target[1] - start[1], target[0] - start[0])
        world.place_vehicle("heliv", start, yaw)
        world.point_gimbal("heliv", target)
        world.advance_to(4.0)  # the gimbal settles on the fire
        with SceneRenderer(world.model, w, h) as renderer:
            world.render(renderer, "heliv", "visual")  # warm-up: texture upload
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                world.render(renderer, "heliv", "visual")
                times.append(time.perf_counter() - t0)
            out[f"render_fps_{w}x{h}"] = round(1.0 / _median(times), 1)
            if w == 640:
                times = []
                for _ in range(max(3, repeats // 3)):
                    t0 = time.perf_counter()
                    frame = world.render(renderer, "heliv", "visual", depth=True, segmentation=True)
                    times.append(time.perf_counter() - t0)
                out["depth_seg_ms_640x480"] = round(1e3 * _median(times), 1)
                ids = np.unique(frame.geom_id[frame.geom_id >= 0])
                cats: dict[str, int] = {}
                for g in ids:
                    c, _ = world.geom_label(int(g))
                    cats[c] = cats.get(c, 0) + 1
                out["view_geoms"] = int(ids.size)
                out["view_geoms_by_category"] = cats
                out["model_geoms"] = int(world.model.ngeom)
    return out


def _step_figures(config: WorldConfig, seconds: float) -> dict[str, float]:
    world = build_world(config, np.random.default_rng(2))
    fire = _central_fire(world)
    plans = {
        "marvin": lawnmower(
            (40.0, 360.0, 40.0, 360.0),
            spacing_m=30.0,
            altitude_m=40.0,
            speed_m_s=6.0,
            terrain=world.terrain,
        ),
        "heliv": orbit(
            np.asarray(fire.centre_xy_m),
            radius_m=60.0,
            altitude_m=60.0,
            speed_m_s=6.0,
            terrain=world.terrain,
        ),
    }
    for name, plan in plans.items():
        world.place_vehicle(name, plan.start.position_m, plan.start.yaw_rad)
        world.set_trajectory(name, plan)
    world.point_gimbal("heliv", np.array([*fire.centre_xy_m, 0.0]))
    world.advance_to(1.0)  # settle
    steps = round(seconds / world.model.opt.timestep)
    t0 = time.perf_counter()
    world.advance_to(world.time_s + seconds)
    rate = steps / (time.perf_counter() - t0)
    # The bare physics rate of the same model: mj_step on a copy of the flying state, refreshed
    # every 50 steps so that the frozen controls never have time to upset the vehicles.
    scratch = mujoco.MjData(world.model)
    elapsed = 0.0
    for start in range(0, steps, 50):
        mujoco.mj_copyData(scratch, world.model, world.data)
        t0 = time.perf_counter()
        for _ in range(min(50, steps - start)):
            mujoco.mj_step(world.model, scratch)
        elapsed += time.perf_counter() - t0
    bare = steps / elapsed
    return {
        "step_rate_hz": round(rate, 0),
        "mj_step_hz": round(bare, 0),
        "timestep_s": float(world.model.opt.timestep),
        "real_time_factor": round(rate * world.model.opt.timestep, 1),
    }


def marker_errors_px(intrinsics: CameraIntrinsics, seed: int = 3) -> np.ndarray:
    """Rendered marker centroids against the fuser's projection, pixels (one per marker)."""
    rng = np.random.default_rng(seed)
    position, target = np.array([2.0, -35.0, 40.0]), np.zeros(3)
    rot = look_at(position, target)
    k = intrinsics
    pinhole = PinholeCamera(k.fx_px, k.fy_px, k.cx_px, k.cy_px, k.width_px, k.height_px)
    markers = []
    while len(markers) < 40:
        p = target + rng.uniform([-25.0, -25.0, -4.0], [25.0, 25.0, 4.0])
        uv, _ = project_points(pinhole, Pose(rot, position), p[None])
        if 12 < uv[0, 0] < k.width_px - 13 and 12 < uv[0, 1] < k.height_px - 13:
            markers.append(p)
    points = np.array(markers)
    centroids, pose_rot, pose_pos = render_markers(k, position, rot, points, radius_m=0.3)
    uv, _ = project_points(pinhole, Pose(pose_rot, pose_pos), points)
    return np.linalg.norm(centroids - uv, axis=1)


def _raster_ms() -> float:
    """``footprint_raster_ms_400`` (module docstring): a random blob over a 400 x 400 grid."""
    from scenes.fire_dynamics import rasterise_footprint

    rng = np.random.default_rng(2)
    mask = rng.random((400, 400)) < 0.3
    best = math.inf
    for _ in range(5):
        t0 = time.perf_counter()
        rasterise_footprint(mask, (0.0, 0.0), 1.0, (0.37, -0.21), 1.0, (400, 400))
        best = min(best, time.perf_counter() - t0)
    return round(1e3 * best, 2)


def run_bench(repeats: int = 30, step_seconds: float = 20.0) -> dict[str, object]:
    """All figures (module docstring)."""
    config = paper_field_config()
    builds = []
    for i in range(3):
        t0 = time.perf_counter()
        world = build_world(config, np.random.default_rng(i))
        builds.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    world.spec.compile()
    mj_compile = time.perf_counter() - t0
    errors = marker_errors_px(CameraIntrinsics(610.0, 580.0, 297.25, 261.8, 640, 480))
    result: dict[str, object] = {
        "compile_s": round(_median(builds), 3),
        "mj_compile_s": round(mj_compile, 3),
        "repeats_compile": len(builds),
        "fires": len(config.fires),
        "distractors": len(config.distractors),
        "heightfield_vertices": int(np.prod(config.terrain.shape)),
    }
    result.update(_render_figures(config, repeats))
    result.update(_step_figures(config, step_seconds))
    result["marker_error_px_mean"] = round(float(errors.mean()), 3)
    result["marker_error_px_max"] = round(float(errors.max()), 3)
    result["footprint_raster_ms_400"] = _raster_ms()
    result["bars"] = {
        "compile_s<=5": result["compile_s"] <= 5.0,
        "render_fps_640x480>=10": result["render_fps_640x480"] >= 10.0,
        "marker_error_px_mean<=0.5": result["marker_error_px_mean"] <= 0.5,
        "footprint_raster_ms_400<=50": result["footprint_raster_ms_400"] <= 50.0,
    }
    return result
