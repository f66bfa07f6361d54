"""``firebench bench fusion``: timing of the fuser's hot paths (medians, milliseconds).

Scenes (all at 1 m resolution, prior 0.01):

* ``predict_ms``: eq. (5) with the paper's isotropic spread kernel, dt = 1 s (the grid's
  predictor, which keeps the kernel of the last dt). Also reported: ``predict_wind_ms``
  (6 m/s wind) and ``predict_slope_ms`` (slope-aware, spatially varying kernel).
* ``fire_update_ms``: one fire-sensor reading (Table 1, 40 x 40 degrees, 60 m range) from 30 m
  above the terrain looking down, no pose sampling (the paper's setting); footprint in
  ``fire_footprint_cells``.
* ``camera_update_ms``: one 640 x 480 segmented image from 80 m altitude, looking 80 m ahead at
  45 degrees down (footprint in ``camera_footprint_cells``, >= 20 000), pose covariance 0.5 m
  and 0.3 degrees (1 sigma), visual-camera model, the image a simulated segmentation of a fire
  with correlated false positives at Table 1's 3 % pixel rate.
* ``alarms_ms``: eq. (16) on a grid with three blobs and scattered noise.
* ``ut_vs_mc``: the camera update by the UT path against the Monte-Carlo reference of eq. (7)
  with 500 samples on the same reading: ``speedup`` (MC time / UT time) and ``max_abs_dp``,
  the largest difference in posterior probability (from the prior 0.01) over the footprint.
  The reference draws its 500 samples as randomised quasi-Monte-Carlo (shifted Halton points,
  ``fusion.reference``), which is unbiased and about a third less noisy than independent
  samples. A 500-sample estimate still has its own noise: ``mc_self_max_abs_dp`` (two
  reference runs with different seeds) shows how much of ``max_abs_dp`` that explains;
  ``max_abs_dp_vs_antithetic_mc_500`` and ``max_abs_dp_vs_mc_4000`` compare with 500
  antithetic and 4000 antithetic samples.

The same scenes are built on a 400 x 400 and a 2000 x 2000 grid; sensor updates cost what
their footprint costs, so the two figures should be close.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from fusion import (
    VISUAL_CAMERA,
    CameraReading,
    FireGrid,
    FireSensorModel,
    FireSensorReading,
    GridConfig,
    GridGeometry,
    PinholeCamera,
    Pose,
    SpreadModel,
    extract_alarms,
    look_at,
    sigmoid,
)
from fusion.camera import camera_candidates, camera_increment
from fusion.logodds import logit
from fusion.reference import camera_log_ratio_monte_carlo
from fusion.transition import Predictor
from scenarios.synthetic import FireDisk, render_segmentation


def _median_ms(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return round(1e3 * float(np.median(ts)), 4)


def _hills(n: int) -> np.ndarray:
    yy, xx = np.mgrid[0:n, 0:n].astype(np.float64)
    return 8.0 * np.sin(xx / 60.0) * np.cos(yy / 80.0) + 0.01 * xx


def _camera_reading(cx: float, cy: float, geo: GridGeometry) -> CameraReading:
    cam = PinholeCamera.from_fov(640, 480, 60.0)
    pos = np.array([cx, cy - 80.0, 80.0])
    pose = Pose(look_at(pos, np.array([cx, cy, 0.0])), pos)
    cov = np.diag([0.5**2] * 3 + [math.radians(0.3) ** 2] * 3)
    img = render_segmentation(
        cam, pose, geo, [FireDisk(cx, cy, 4.0)], VISUAL_CAMERA, np.random.default_rng(0)
    )
    return CameraReading(0.0, img, cam, pose, cov, VISUAL_CAMERA)


def bench_grid(n: int, repeats: int) -> dict[str, float]:
    """Timings on an ``n x n`` grid at 1 m."""
    flat = GridGeometry.flat((0.0, 0.0), 1.0, (n, n))
    hills = GridGeometry((0.0, 0.0), 1.0, _hills(n))
    grid = FireGrid(hills, GridConfig(prior=0.01))
    rng = np.random.default_rng(1)
    grid.logodds += rng.normal(0.0, 0.5, grid.logodds.shape).astype(np.float32)
    base = grid.logodds.copy()
    bounds = grid.bounds
    out: dict[str, float] = {}
    for key, model in (
        ("predict_ms", SpreadModel(rate_of_spread_mps=0.05)),
        (
            "predict_wind_ms",
            SpreadModel(rate_of_spread_mps=0.05, wind_speed_mps=6.0, wind_from_deg=225.0),
        ),
        ("predict_slope_ms", SpreadModel(rate_of_spread_mps=0.05, slope_aware=True)),
    ):
        predictor = Predictor(model, hills)
        work = base.copy()
        out[key] = _median_ms(lambda p=predictor, w=work: p.predict(w, 1.0, bounds), repeats)
    c = 0.5 * n
    zc = float(hills.elevation_m[int(c), int(c)])
    pos = np.array([c, c, zc + 30.0])
    fire = FireSensorReading(
        0.0, True, Pose(look_at(pos, pos + np.array([0.0, 1e-3, -1.0])), pos), FireSensorModel()
    )
    inc = fire.increment(hills)
    out["fire_update_ms"] = _median_ms(lambda: grid.apply(fire), repeats)
    out["fire_footprint_cells"] = int(np.count_nonzero(inc.values))
    cam = _camera_reading(c, c, flat)
    cam_grid = FireGrid(flat, GridConfig(prior=0.01))
    out["camera_update_ms"] = _median_ms(lambda: cam_grid.apply(cam), repeats)
    out["camera_footprint_cells"] = int(camera_candidates(cam, flat)[1].size)
    alarm_l = np.full((n, n), np.float32(logit(0.01)))
    for r, cc in ((0.3, 0.3), (0.5, 0.6), (0.7, 0.2)):
        alarm_l[int(r * n) : int(r * n) + 12, int(cc * n) : int(cc * n) + 9] = np.float32(
            logit(0.9)
        )
    noise = rng.random((n, n)) < 0.001
    alarm_l[noise] = np.float32(logit(0.7))
    out["alarms_ms"] = _median_ms(lambda: extract_alarms(alarm_l, None, 0.5, flat), repeats)
    return out


def bench_ut_vs_mc(repeats: int) -> dict[str, float]:
    """UT path against the Monte-Carlo reference (500 samples) on the 400 x 400 camera scene."""
    geo = GridGeometry.flat((0.0, 0.0), 1.0, (400, 400))
    rd = _camera_reading(200.0, 200.0, geo)
    ut_ms = _median_ms(lambda: camera_increment(rd, geo), repeats)
    inc = camera_increment(rd, geo)
    t0 = time.perf_counter()
    _, mc = camera_log_ratio_monte_carlo(rd, geo, 500, np.random.default_rng(11), "halton")
    mc_ms = 1e3 * (time.perf_counter() - t0)
    _, mc_b = camera_log_ratio_monte_carlo(rd, geo, 500, np.random.default_rng(12), "halton")
    _, mc_anti = camera_log_ratio_monte_carlo(rd, geo, 500, np.random.default_rng(14))
    _, mc_4k = camera_log_ratio_monte_carlo(rd, geo, 4000, np.random.default_rng(13))
    l0 = float(logit(0.01))

    def post(v: np.ndarray) -> np.ndarray:
        return sigmoid(l0 + np.asarray(v, dtype=np.float64))

    p_ut = post(inc.values)
    return {
        "ut_ms": ut_ms,
        "mc_ms": round(mc_ms, 1),
        "mc_samples": 500,
        "speedup": round(mc_ms / ut_ms, 1),
        "max_abs_dp": round(float(np.abs(p_ut - post(mc)).max()), 5),
        "mc_sampler": "halton (randomised QMC)",
        "mc_self_max_abs_dp": round(float(np.abs(post(mc_b) - post(mc)).max()), 5),
        "max_abs_dp_vs_antithetic_mc_500": round(float(np.abs(p_ut - post(mc_anti)).max()), 5),
        "max_abs_dp_vs_mc_4000": round(float(np.abs(p_ut - post(mc_4k)).max()), 5),
        "prior": 0.01,
    }


def run_bench(repeats: int = 30, large: int = 2000) -> dict[str, dict[str, float]]:
    """All figures, keyed as ``{"grid_400": ..., "grid_<large>": ..., "ut_vs_mc": ...}``."""
    return {
        "grid_400": bench_grid(400, repeats),
        f"grid_{large}": bench_grid(large, max(3, repeats // 3)),
        "ut_vs_mc": bench_ut_vs_mc(max(3, repeats // 3)),
    }


def write_json(result: dict, path: Path) -> None:
    """Write ``result`` atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(result, indent=2))
    tmp.replace(path)
