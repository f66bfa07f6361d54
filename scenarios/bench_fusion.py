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
* ``ut_vs_mc``: the camera update by the UT path against the independent Monte-Carlo
  evaluation of eq. (7) (:mod:`fusion.reference_eq7`, 500 pose samples) on the same reading:
  ``speedup`` (MC time / UT time).
* ``camera_models``: for each camera likelihood (``marginal``, eq. 7; ``paper``, eq. 15 as
  written), ``camera_update_ms`` on the 400 x 400 scene above, and, on a view of a small fire
  (the 2 m shrub of ``paper_field_test`` seen by HELIV's 320 x 240 IR camera from its orbit,
  30 m out and 60 m up, with 0.3 m and 1 degree of pose uncertainty, IR of Table 1),
  ``max_abs_dp_vs_mc``: the largest difference, over the 31 x 31 cells around the fire whose
  samples all land on the image, between the posteriors that the fast path and the
  independent Monte-Carlo (``mc_samples`` = 40 000 pose samples) give from p = 0.5 (the alarm
  threshold, where a difference moves a decision). ``mc_noise_floor_dp`` is the largest
  1.96-standard-error of the reference's own posterior there: differences at that level are
  the reference's noise. ``fire_cell_log_ratio`` is the fire cell's evidence (fast path).
* ``spread``: a certain one-cell fire (``R0 = 0.1`` m/s, 1 s steps, 1 m grid): the speed of
  its ``p = 1/2`` front between 100 s and 350 s along the eight neighbour directions over
  ``R0`` (``front_speed_over_r0``: their median; ``by_direction``), the front's distance at
  350 s over ``R0 t``, and with a 4 m/s wind the downwind / upwind speed ratio against the
  documented ``exp(2 c_w U)``.

The same scenes are built on a 400 x 400 and a 2000 x 2000 grid; sensor updates cost what
their footprint costs, so the two figures should be close.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from fusion import (
    IR_CAMERA,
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
from fusion.camera import CAMERA_LIKELIHOODS, camera_candidates, camera_increment
from fusion.logodds import logit
from fusion.reference_eq7 import camera_eq7_monte_carlo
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
    """UT path against the independent Monte-Carlo (500 samples) on the 400 x 400 scene."""
    geo = GridGeometry.flat((0.0, 0.0), 1.0, (400, 400))
    rd = _camera_reading(200.0, 200.0, geo)
    ut_ms = _median_ms(lambda: camera_increment(rd, geo), repeats)
    t0 = time.perf_counter()
    camera_eq7_monte_carlo(rd, geo, 500, np.random.default_rng(11))
    mc_ms = 1e3 * (time.perf_counter() - t0)
    return {
        "ut_ms": ut_ms,
        "mc_ms": round(mc_ms, 1),
        "mc_samples": 500,
        "speedup": round(mc_ms / ut_ms, 1),
    }


def _small_fire_view() -> tuple[GridGeometry, CameraReading, np.ndarray]:
    """The 2 m shrub seen by HELIV's IR camera from its orbit, 1 degree of attitude sigma."""
    geo = GridGeometry.flat((0.0, 0.0), 1.0, (120, 120))
    cam = PinholeCamera.from_fov(320, 240, 45.0)
    pos = np.array([60.0, 30.0, 60.0])
    pose = Pose(look_at(pos, np.array([60.0, 60.0, 0.0])), pos)
    cov = np.diag([0.3**2] * 3 + [math.radians(1.0) ** 2] * 3)
    img = render_segmentation(
        cam,
        pose,
        geo,
        [FireDisk(60.0, 60.0, 1.0)],
        replace(IR_CAMERA, p_f=0.0),
        np.random.default_rng(0),
    )
    near = np.zeros(geo.shape, bool)
    near[45:76, 45:76] = True
    return geo, CameraReading(0.0, img, cam, pose, cov, IR_CAMERA), near


def bench_camera_models(repeats: int, mc_samples: int = 40_000) -> dict[str, dict]:
    """Both camera likelihoods: update time, and agreement with the independent eq. (7) MC."""
    out: dict[str, dict] = {}
    geo400 = GridGeometry.flat((0.0, 0.0), 1.0, (400, 400))
    big = _camera_reading(200.0, 200.0, geo400)
    geo, view, near = _small_fire_view()
    for k, lik in enumerate(CAMERA_LIKELIHOODS):
        rd400 = replace(big, model=replace(big.model, likelihood=lik))
        grid = FireGrid(geo400, GridConfig(prior=0.01))
        rd = replace(view, model=replace(view.model, likelihood=lik))
        inc = camera_increment(rd, geo)
        fast = np.zeros(geo.shape)
        fast[inc.window] = inc.values
        mc = camera_eq7_monte_carlo(rd, geo, mc_samples, np.random.default_rng(100 + k), cells=near)
        cells = mc.interior
        p_fast = sigmoid(fast[cells].astype(np.float64))
        p_mc = sigmoid(mc.log_ratio[cells])
        out[lik] = {
            "camera_update_ms": _median_ms(lambda g=grid, r=rd400: g.apply(r), repeats),
            "max_abs_dp_vs_mc": round(float(np.abs(p_fast - p_mc).max()), 5),
            "mc_noise_floor_dp": round(
                float(np.max(1.96 * p_mc * (1.0 - p_mc) * mc.std_error[cells])), 5
            ),
            "mc_samples": mc_samples,
            "cells_compared": int(cells.sum()),
            "prior": 0.5,
            "fire_cell_log_ratio": round(float(fast[60, 60]), 4),
        }
    return out


def _front_m(p: np.ndarray, centre: tuple[int, int], step: tuple[int, int]) -> float:
    """Distance from ``centre`` along a neighbour step to the p = 1/2 crossing, metres."""
    r, c = centre
    vals = []
    while 0 <= r < p.shape[0] and 0 <= c < p.shape[1]:
        vals.append(float(p[r, c]))
        r, c = r + step[0], c + step[1]
    k = next(i for i, v in enumerate(vals) if v <= 0.5)
    return (k - 1 + (vals[k - 1] - 0.5) / (vals[k - 1] - vals[k])) * math.hypot(*step)


def bench_spread(r0_mps: float = 0.1) -> dict:
    """The front of a certain one-cell fire: speed over R0 in eight directions, wind ratio."""
    steps = [(0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1)]

    def fronts(model: SpreadModel, shape: tuple[int, int], times: tuple[float, ...]) -> dict:
        grid = FireGrid(GridGeometry.flat((0.0, 0.0), 1.0, shape), spread=model)
        centre = (shape[0] // 2, shape[1] // 2)
        grid.logodds[centre] = grid.bounds[1]
        out = {}
        for t_end in times:
            for t in np.arange(grid.time_s + 1.0, t_end + 1e-9, 1.0):
                grid.predict_to(float(t))
            out[t_end] = [_front_m(grid.probability(), centre, s) for s in steps]
        return out

    t0 = time.perf_counter()
    iso = fronts(SpreadModel(rate_of_spread_mps=r0_mps), (101, 101), (100.0, 350.0))
    speed = [(b - a) / 250.0 / r0_mps for a, b in zip(iso[100.0], iso[350.0], strict=True)]
    wind = SpreadModel(rate_of_spread_mps=r0_mps, wind_speed_mps=4.0, wind_from_deg=270.0)
    windy = fronts(wind, (91, 181), (100.0, 300.0))
    down = (windy[300.0][0] - windy[100.0][0]) / 200.0  # step (0, 1): east, downwind
    up = (windy[300.0][4] - windy[100.0][4]) / 200.0  # step (0, -1): west, upwind
    return {
        "r0_mps": r0_mps,
        "front_speed_over_r0": round(float(np.median(speed)), 4),
        "by_direction": {
            f"{s[0]:+d},{s[1]:+d}": round(v, 4) for s, v in zip(steps, speed, strict=True)
        },
        "front_at_350s_over_r0_t": round(float(np.median(iso[350.0])) / (350.0 * r0_mps), 4),
        "downwind_over_upwind": round(down / up, 4),
        "documented_downwind_over_upwind": round(
            math.exp(2.0 * wind.wind_coefficient_s_per_m * wind.wind_speed_mps), 4
        ),
        "wall_s": round(time.perf_counter() - t0, 2),
    }


def run_bench(repeats: int = 30, large: int = 2000) -> dict[str, dict[str, float]]:
    """All figures: ``grid_400``, ``grid_<large>``, ``ut_vs_mc``, ``camera_models``, ``spread``.

    ``camera_update_ms`` and ``spread.front_speed_over_r0`` are also copied to the top level.
    """
    result: dict = {
        "grid_400": bench_grid(400, repeats),
        f"grid_{large}": bench_grid(large, max(3, repeats // 3)),
        "ut_vs_mc": bench_ut_vs_mc(max(3, repeats // 3)),
        "camera_models": bench_camera_models(repeats),
        "spread": bench_spread(),
    }
    result["camera_update_ms"] = result["grid_400"]["camera_update_ms"]
    result["front_speed_over_r0"] = result["spread"]["front_speed_over_r0"]
    return result
