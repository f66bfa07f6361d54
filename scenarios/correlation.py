"""How correlated a camera's successive frames are as evidence: ``firebench correlation``.

The grid's Bayes update takes readings at different instants as independent (eq. 4). A camera
taking several frames a second is not: the view, the smoke drifting in front of the flames,
the flicker state and the segmenter's misses persist from one frame to the next. This module
measures, over a scenario's seeds, the *integrated autocorrelation time* ``tau_int`` of each
camera's per-frame evidence at the fires, the figure that ``fuser.ir_correlation_s`` and
``fuser.visual_correlation_s`` take (the tempered likelihood of :mod:`fusion.camera`: each
frame's log ratio times ``frame interval / tau_int``).

Method:

1. Each seed's mission is flown as ``firebench run`` flies it. Every camera reading the
   confirmer sends is also evaluated *untempered* (evidence weight 1) at the cell of each
   fire's ignition point. A fire's *series* in one confirmer view is its cell's log ratio in
   the consecutive frames of that view whose footprint holds the cell; a frame without it, or
   a gap of more than 1.5 frame intervals, ends the series. Series shorter than
   ``min_frames`` are left out.
2. The series of one camera are pooled: with each series centred on its own mean, the
   autocovariance at lag ``k`` is ``C(k) = sum_series sum_i x_i x_{i+k} / sum_series n``
   (the biased estimator, whose positive-definite form the windowing needs),
   ``rho(k) = C(k) / C(0)`` and ``tau(M) = 1 + 2 sum_{k=1..M} rho(k)`` frames. The window
   ``M`` is Sokal's automatic one, the smallest ``M >= c tau(M)`` with ``c = 5`` (Madras and
   Sokal 1988, J. Stat. Phys. 50, 109-186; Sokal 1997, "Monte Carlo methods in statistical
   mechanics", NATO ASI Series B 361): long enough to hold the correlated part, short
   enough to keep the noise of the far lags out. ``tau_int_s = tau(M) * dt``.
3. The same estimate per series (its median and quartiles) shows how much views differ.

For a first-order autoregressive series of lag-one correlation ``r``, ``tau_int = (1 + r) /
(1 - r)`` frames (tested); for independent frames it is 1, and then the weight is 1.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from fusion import CameraReading, camera_increment, evidence_weight
from scenarios.spec import ScenarioError

#: Sokal's window constant ``c`` (module docstring).
SOKAL_C = 5.0


def autocorrelation(series: Sequence[np.ndarray], max_lag: int) -> np.ndarray:
    """Pooled normalised autocorrelation ``rho(0..max_lag)`` of series, each about its mean.

    Lags beyond a series' length take nothing from it; ``rho(0) = 1``.
    """
    if max_lag < 0:
        raise ScenarioError(f"max_lag: must be >= 0, got {max_lag}")
    num = np.zeros(max_lag + 1)
    total = 0
    for x in series:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 1 or x.size == 0 or not np.all(np.isfinite(x)):
            raise ScenarioError("series: each must be a non-empty 1-D array of finite numbers")
        x = x - x.mean()
        total += x.size
        for k in range(min(max_lag, x.size - 1) + 1):
            num[k] += float(np.dot(x[: x.size - k], x[k:]))
    if total == 0 or num[0] <= 0.0:
        raise ScenarioError("series: no variance to correlate (constant or empty series)")
    return num / num[0]


def integrated_autocorrelation_time(
    series: Sequence[np.ndarray], c: float = SOKAL_C
) -> tuple[float, int]:
    """``(tau_int in samples, window M)`` of pooled series, Sokal's automatic window.

    The biased autocorrelation of a centred series sums to -1/2 over all its lags, so a
    window always closes in the end; one wider than half the longest series measures the
    series' length rather than its correlation, and is refused.

    Raises:
        ScenarioError: if the series hold no variance, or are too short for the window.
    """
    longest = max((len(x) for x in series), default=0)
    rho = autocorrelation(series, max(longest - 1, 0))
    tau = 1.0
    for m in range(1, rho.size):
        tau += 2.0 * rho[m]
        if m >= c * tau:
            if 2 * m > longest:
                break
            return tau, m
    raise ScenarioError(
        f"series: too short for Sokal's window (longest {longest} samples; the window "
        f"needs at most half of it)"
    )


def fire_cells(world, geometry) -> dict[str, tuple[int, int]]:
    """Grid (row, column) of each fire's ignition point (as the world placed it) in the grid."""
    x0, y0 = geometry.origin_m
    res = geometry.resolution_m
    ny, nx = geometry.shape
    out = {}
    for f in world.config.fires:
        col = math.floor((f.centre_xy_m[0] - x0) / res)
        row = math.floor((f.centre_xy_m[1] - y0) / res)
        if 0 <= row < ny and 0 <= col < nx:
            out[f.fire_id] = (row, col)
    return out


class EvidenceRecorder:
    """Camera observer for :func:`scenarios.mission.run_mission`.

    Keeps the untempered log ratio of every reading at the fires' cells, by (camera, view,
    fire): ``samples[(camera, view, fire)]`` is a list of ``(time_s, log_ratio)``.
    """

    def __init__(self, geometry, cells: dict[str, tuple[int, int]]):
        self.geometry = geometry
        self.cells = cells
        self.samples: dict[tuple[str, int, str], list[tuple[float, float]]] = {}

    def __call__(self, view: int, reading: CameraReading) -> None:
        """Record one reading (a frame whose footprint misses a fire's cell adds nothing)."""
        camera = reading.source.rsplit("/", 1)[-1]
        untempered = dataclasses.replace(
            reading, model=dataclasses.replace(reading.model, evidence_weight=1.0)
        )
        inc = camera_increment(untempered, self.geometry)
        h, w = inc.values.shape
        for fire, (row, col) in self.cells.items():
            r, c = row - inc.row0, col - inc.col0
            if 0 <= r < h and 0 <= c < w and inc.values[r, c] != 0.0:
                key = (camera, view, fire)
                self.samples.setdefault(key, []).append((reading.time_s, float(inc.values[r, c])))

    def series(self, camera: str, interval_s: float, min_frames: int) -> list[np.ndarray]:
        """The camera's series (module docstring), split at gaps, at least ``min_frames``."""
        out = []
        for (cam, _, _), samples in sorted(self.samples.items()):
            if cam != camera:
                continue
            run: list[float] = []
            last = None
            for t, v in samples:
                if last is not None and t - last > 1.5 * interval_s:
                    if len(run) >= min_frames:
                        out.append(np.array(run))
                    run = []
                run.append(v)
                last = t
            if len(run) >= min_frames:
                out.append(np.array(run))
        return out


def measure_correlation(
    s,
    seeds: Sequence[int],
    *,
    min_frames: int = 20,
    progress: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Fly ``s`` at each seed and measure each camera's ``tau_int`` (module docstring).

    Returns ``correlation.json``'s content but ``quick`` (the command adds it):
    ``scenario``, ``seeds``, ``min_frames`` and ``cameras``, per camera the confirmer carries
    ``rate_hz``, ``frame_interval_s``, ``series``, ``frames`` and, when it has series,
    ``tau_int_frames``, ``tau_int_s``, ``window_frames``, ``evidence_weight`` and
    ``per_series_tau_int_s``: the quartiles over the series long enough for a window of
    their own (``n`` of them; null when none is); ``unmeasured`` instead says why series too
    short for the window could not be measured (longer views, or more seeds, are needed).
    """
    from scenarios.mission import build_scenario_world, grid_geometry, run_mission

    if min_frames < 2:
        raise ScenarioError(f"--min-frames: must be >= 2, got {min_frames}")
    confirmer = s.vehicle("confirmer")
    if confirmer is None or (confirmer.sensors.ir is None and confirmer.sensors.visual is None):
        raise ScenarioError(f"{s.source or s.name}: no confirmer with a camera to measure")
    rates = {
        cam: getattr(confirmer.sensors, cam).rate_hz
        for cam in ("ir", "visual")
        if getattr(confirmer.sensors, cam) is not None
    }
    recorders = []
    for seed in seeds:
        run = dataclasses.replace(s, seed=int(seed))
        world = build_scenario_world(run)  # the fires' cells (the mission builds its own)
        geometry = grid_geometry(run, world)
        rec = EvidenceRecorder(geometry, fire_cells(world, geometry))
        run_mission(run, media=False, camera_observer=rec)
        recorders.append(rec)
        if progress is not None:
            progress(int(seed))
    cameras = {}
    for cam, rate in rates.items():
        dt = 1.0 / rate
        series = [x for rec in recorders for x in rec.series(cam, dt, min_frames)]
        entry: dict[str, Any] = {
            "rate_hz": rate,
            "frame_interval_s": dt,
            "series": len(series),
            "frames": int(sum(x.size for x in series)),
        }
        if series:
            try:
                tau, window = integrated_autocorrelation_time(series)
            except ScenarioError as exc:  # this camera's series cannot be measured; the others may
                entry["unmeasured"] = str(exc)
                cameras[cam] = entry
                continue
            own = []
            for x in series:
                try:
                    own.append(integrated_autocorrelation_time([x])[0] * dt)
                except ScenarioError:
                    pass
            q = [round(v, 3) for v in np.percentile(own, [25, 50, 75])] if own else [None] * 3
            entry.update(
                tau_int_frames=round(tau, 3),
                tau_int_s=round(tau * dt, 3),
                window_frames=window,
                evidence_weight=round(evidence_weight(dt, tau * dt), 4),
                per_series_tau_int_s={
                    "n": len(own),
                    "p25": q[0],
                    "median": q[1],
                    "p75": q[2],
                },
            )
        cameras[cam] = entry
    return {
        "scenario": s.name,
        "seeds": [int(x) for x in seeds],
        "min_frames": min_frames,
        "cameras": cameras,
    }
