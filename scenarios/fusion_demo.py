"""The paper's mission in miniature on synthetic readings: search, alarm, confirm, localise.

A 400 m x 400 m field with a 1 m grid (section 4.1) over seeded procedural hills holds one small
fire. MARVIN sweeps the field in lanes with its fire sensor (section 3.2); every ``alarm period``
the grid's high-probability regions become alarms (section 3.4). HELIV then orbits each live
alarm and takes segmented IR images (section 3.3) that confirm or discard it and shrink its
uncertainty, as in the paper's Fig. 7. The readings come from :mod:`scenarios.synthetic`; the
fuser receives only pose *estimates*. Outputs: grid PNGs per phase and a JSON report.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from fusion import (
    IR_CAMERA,
    AlarmConfig,
    AlarmTracker,
    CameraReading,
    FireGrid,
    FireSensorModel,
    FireSensorReading,
    GridConfig,
    GridGeometry,
    PinholeCamera,
    Pose,
    SpreadModel,
    look_at,
)
from scenarios.synthetic import FireDisk, fire_cells, render_segmentation, simulate_fire_sensor

_FIELD_M = 400.0
_RESOLUTION_M = 1.0


@dataclass(frozen=True)
class DemoConfig:
    """Parameters of the demo mission (units in the names).

    Attributes:
        seed: master seed; every random stream is spawned from it.
        altitude_agl_m: MARVIN's height above the terrain.
        lane_spacing_m: distance between sweep lanes.
        speed_mps: MARVIN's ground speed.
        sensor_rate_hz: fire-sensor reading rate.
        fire_radius_m: radius of the true fire.
        orbit_radius_m: HELIV's orbit radius around an alarm.
        orbit_altitude_m: HELIV's height above the alarm.
        images_per_alarm: IR images taken around each alarm.
    """

    seed: int = 7
    altitude_agl_m: float = 30.0
    lane_spacing_m: float = 20.0
    speed_mps: float = 8.0
    sensor_rate_hz: float = 2.0
    fire_radius_m: float = 1.5
    orbit_radius_m: float = 60.0
    orbit_altitude_m: float = 60.0
    images_per_alarm: int = 12


def procedural_hills(rng: np.random.Generator, n: int, relief_m: float = 15.0) -> np.ndarray:
    """Smooth seeded terrain: a sum of broad Gaussian hills, (n, n) metres."""
    yy, xx = np.mgrid[0:n, 0:n].astype(np.float64)
    z = np.zeros((n, n))
    for _ in range(6):
        cx, cy = rng.uniform(0, n, 2)
        s = rng.uniform(0.15, 0.35) * n
        z += rng.uniform(-1.0, 1.0) * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * s * s))
    z -= z.min()
    return relief_m * z / max(z.max(), 1e-9)


def _noisy(pose: Pose, cov: np.ndarray, rng: np.random.Generator) -> Pose:
    return pose.perturbed(rng.multivariate_normal(np.zeros(6), cov))


def _snapshot(grid: FireGrid, truth: FireDisk, path: Path) -> None:
    """PNG of the grid (north up): the whole field, and beside it a 4x zoom on the true fire."""
    p = grid.probability()[::-1]
    img = cv2.applyColorMap((255 * p).astype(np.uint8), cv2.COLORMAP_INFERNO)
    ny, nx = grid.geometry.shape
    col = int((truth.x_m - grid.geometry.origin_m[0]) / grid.geometry.resolution_m)
    row = ny - 1 - int((truth.y_m - grid.geometry.origin_m[1]) / grid.geometry.resolution_m)
    half = min(ny, nx) // 8
    r0, c0 = int(np.clip(row - half, 0, ny - 2 * half)), int(np.clip(col - half, 0, nx - 2 * half))
    zoom = cv2.resize(
        img[r0 : r0 + 2 * half, c0 : c0 + 2 * half], (ny, ny), interpolation=cv2.INTER_NEAREST
    )
    k = ny / (2 * half)
    zc, zr = int((col - c0 + 0.5) * k), int((row - r0 + 0.5) * k)
    cv2.circle(
        zoom, (zc, zr), int(truth.radius_m / grid.geometry.resolution_m * k), (255, 255, 0), 1
    )
    cv2.rectangle(img, (c0, r0), (c0 + 2 * half, r0 + 2 * half), (255, 255, 0), 1)
    out = np.concatenate([img, np.full((ny, 4, 3), 255, np.uint8), zoom], axis=1)
    tmp = path.with_name(path.stem + ".tmp.png")
    if not cv2.imwrite(str(tmp), out):
        raise OSError(f"{tmp}: could not write PNG")
    tmp.replace(path)


def _alarm_json(tracker: AlarmTracker, truth: FireDisk, truth_cells: np.ndarray) -> list[dict]:
    out = []
    truth_flat = np.flatnonzero(truth_cells)
    for a in tracker.alarms.values():
        t, mean, cov, mass, peak = a.history[-1]
        out.append(
            {
                "id": a.id,
                "status": a.status.value,
                "last_seen_s": t,
                "mean_m": [round(float(v), 3) for v in mean],
                "covariance_xy_m2": [[round(float(v), 4) for v in r] for r in cov[:2, :2]],
                "mass": round(mass, 3),
                "peak": round(peak, 5),
                "error_to_truth_m": round(math.hypot(mean[0] - truth.x_m, mean[1] - truth.y_m), 3),
                "contains_truth": bool(
                    a.region is not None and np.intersect1d(a.region.cells, truth_flat).size
                ),
            }
        )
    return out


def run_demo(config: DemoConfig, out_dir: Path | None) -> dict:
    """Run the mission; write PNGs and ``report.json`` to ``out_dir`` (if given).

    Returns:
        The report as a dict (identical for identical configs: all randomness is seeded).
    """
    seeds = np.random.SeedSequence(config.seed).spawn(5)
    rng_world, rng_uv, rng_nav_m, rng_cam, rng_nav_h = (np.random.default_rng(s) for s in seeds)
    n = int(_FIELD_M / _RESOLUTION_M)
    geo = GridGeometry((0.0, 0.0), _RESOLUTION_M, procedural_hills(rng_world, n), 0.2)
    fx, fy = rng_world.uniform(60.0, 340.0, 2)
    truth = FireDisk(float(fx), float(fy), config.fire_radius_m)
    truth_cells = fire_cells(geo, [truth])
    grid = FireGrid(geo, GridConfig(prior=0.01), SpreadModel(rate_of_spread_mps=0.005))
    tracker = AlarmTracker(AlarmConfig(threshold=0.5, period_s=5.0, confirm_probability=0.99))
    model = FireSensorModel()
    marvin_cov = np.diag([0.3**2] * 3 + [math.radians(0.5) ** 2] * 3)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)

    # Phase 1: MARVIN's lawnmower sweep with the fire sensor.
    t, dt = 0.0, 1.0 / config.sensor_rate_hz
    step = config.speed_mps * dt
    lanes = np.arange(config.lane_spacing_m / 2, _FIELD_M, config.lane_spacing_m)
    n_readings = 0
    for i, x in enumerate(lanes):
        ys = np.arange(0.0, _FIELD_M + 1e-9, step)
        for y in ys if i % 2 == 0 else ys[::-1]:
            zc = float(geo.elevation_m[min(int(y), n - 1), min(int(x), n - 1)])
            pos = np.array([x, y, zc + config.altitude_agl_m])
            true_pose = Pose(look_at(pos, pos + np.array([0.0, 1e-3, -1.0])), pos)
            detected = simulate_fire_sensor(model, true_pose, geo, truth_cells, rng_uv)
            estimate = _noisy(true_pose, marvin_cov, rng_nav_m)
            grid.apply(FireSensorReading(t, detected, estimate, model, source="marvin/uv"))
            tracker.update(grid)
            n_readings += 1
            t += dt
    tracker.update(grid, force=True)
    after_sweep = _alarm_json(tracker, truth, truth_cells)
    if out_dir is not None:
        _snapshot(grid, truth, out_dir / "grid_1_after_sweep.png")

    # Phase 2: HELIV orbits each live alarm with its IR camera.
    cam = PinholeCamera.from_fov(320, 240, 40.0)
    heliv_cov = np.diag([0.5**2] * 3 + [math.radians(0.3) ** 2] * 2 + [math.radians(0.6) ** 2])
    n_images = 0
    for alarm in sorted(tracker.live, key=lambda a: a.id):
        centre = alarm.region.mean_m.copy()
        for k in range(config.images_per_alarm):
            t += 1.0
            ang = 2 * math.pi * k / config.images_per_alarm
            pos = centre + np.array(
                [
                    config.orbit_radius_m * math.cos(ang),
                    config.orbit_radius_m * math.sin(ang),
                    config.orbit_altitude_m,
                ]
            )
            true_pose = _noisy(Pose(look_at(pos, centre), pos), heliv_cov, rng_nav_h)
            image = render_segmentation(cam, true_pose, geo, [truth], IR_CAMERA, rng_cam)
            estimate = Pose(look_at(pos, centre), pos)
            grid.apply(
                CameraReading(t, image, cam, estimate, heliv_cov, IR_CAMERA, source="heliv/ir")
            )
            n_images += 1
            tracker.update(grid)
    tracker.update(grid, force=True)
    after_cameras = _alarm_json(tracker, truth, truth_cells)
    if out_dir is not None:
        _snapshot(grid, truth, out_dir / "grid_2_after_cameras.png")

    report = {
        "config": config.__dict__,
        "truth": {"x_m": truth.x_m, "y_m": truth.y_m, "radius_m": truth.radius_m},
        "fire_sensor_readings": n_readings,
        "camera_images": n_images,
        "mission_time_s": t,
        "alarms_after_sweep": after_sweep,
        "alarms_after_cameras": after_cameras,
    }
    if out_dir is not None:
        tmp = out_dir / "report.json.tmp"
        tmp.write_text(json.dumps(report, indent=2))
        tmp.replace(out_dir / "report.json")
        grid.save(out_dir / "grid.npz")
    return report
