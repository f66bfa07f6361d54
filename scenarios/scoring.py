"""Scoring a mission against ground truth: the metrics of ``metrics.json``.

Pure functions of the :class:`scenarios.mission.MissionLog` (and, for the grid, of arrays):

* **alarms**: each alarm is matched to the nearest burning fire (at the time of its last
  position estimate) whose centre lies within ``MATCH_RADIUS_M`` of that estimate, or one of
  whose burning cells lies within ``FRONT_MATCH_RADIUS_M``; an alarm matched to no fire is a
  false alarm. A spreading front tens of metres across breaks into several alarm regions,
  each on the front: they are that fire's alarms, not false ones, however far they lie from
  its centre. ``error_m`` over time is the distance from each evaluation's estimate to its
  fire's centre at that evaluation: a point-fire metric, which for such a fragment measures
  how far it lies from the centre of the whole fire (so a confirmed fragment counts in
  ``final_error_m`` and the NEES).
* **detection**: ``time_to_first_alarm_s`` (from the first ignition to the first alarm that
  matches a fire), ``time_to_confirm_s`` (to the first confirmation of such an alarm),
  ``final_error_m`` (largest error of the confirmed true alarms at the end),
  ``false_alarms_raised``, ``false_alarms_discarded``, ``false_alarms_confirmed``,
  ``false_alarms_pending`` (still pending when the run ended),
  ``missed_fires`` (fires that burn at the end with no confirmed alarm matched to them).
* **grid**: the final grid against the burning footprint (a cell is positive when it burns
  at all): the Brier score, the log loss, the area under the ROC curve (Mann-Whitney with
  mid-ranks for ties; null when every cell is of one class) and the expected calibration
  error over ``ECE_BINS`` equal-width bins.
* **sensors**: per sensor, the run's own P_D (detections among readings with fire in view)
  and P_F (detections among those without), with their counts.
* **consistency**: the mean normalised estimation error squared (NEES) of the confirmed true
  alarms in the horizontal plane, ``e^T C^-1 e`` with ``e`` the last estimate's error against
  the fire's centre at that estimate's time and ``C`` its 2x2 covariance; for an honest
  covariance its mean is 2 (the degrees of freedom).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

MATCH_RADIUS_M = 15.0
# An alarm on a front sits on it: in spreading_fire (full, seed 14) the 59 alarms of a 60 m
# ring lay 0.1-6.3 m from its nearest burning cell (median 1.5 m), 6.5-40 m from its centre.
# Half of MATCH_RADIUS_M, so that for a compact fire (radius <= 7.5 m: every static fire in
# the bundled scenarios) the footprint rule matches nothing the centre rule does not.
FRONT_MATCH_RADIUS_M = 7.5
ECE_BINS = 10
_EPS = 1e-12


def brier_score(p: np.ndarray, y: np.ndarray) -> float:
    """Mean squared difference of probabilities and outcomes."""
    p, y = np.asarray(p, float).ravel(), np.asarray(y, float).ravel()
    return float(np.mean((p - y) ** 2))


def log_loss(p: np.ndarray, y: np.ndarray, eps: float = 1e-7) -> float:
    """Mean negative log likelihood of the outcomes, probabilities clipped to ``[eps, 1-eps]``."""
    p = np.clip(np.asarray(p, float).ravel(), eps, 1.0 - eps)
    y = np.asarray(y, bool).ravel()
    return float(-np.mean(np.where(y, np.log(p), np.log1p(-p))))


def auroc(p: np.ndarray, y: np.ndarray) -> float | None:
    """Area under the ROC curve: the Mann-Whitney U over ``n_pos n_neg`` (mid-ranks for ties).

    Returns None when ``y`` holds a single class.
    """
    p = np.asarray(p, float).ravel()
    y = np.asarray(y, bool).ravel()
    n_pos = int(y.sum())
    n_neg = y.size - n_pos
    if n_pos == 0 or n_neg == 0:
        return None
    order = np.argsort(p, kind="mergesort")
    sorted_p = p[order]
    ranks = np.empty(p.size, float)
    # mid-ranks: each run of equal values gets the mean of its 1-based positions
    starts = np.flatnonzero(np.r_[True, sorted_p[1:] != sorted_p[:-1]])
    ends = np.r_[starts[1:], p.size]
    mid = 0.5 * (starts + ends - 1) + 1.0
    ranks[order] = np.repeat(mid, ends - starts)
    u = ranks[y].sum() - n_pos * (n_pos + 1) / 2.0
    return float(u / (n_pos * n_neg))


def expected_calibration_error(p: np.ndarray, y: np.ndarray, bins: int = ECE_BINS) -> float:
    """``sum_b (n_b / N) |mean(p_b) - mean(y_b)|`` over equal-width probability bins."""
    p = np.asarray(p, float).ravel()
    y = np.asarray(y, float).ravel()
    idx = np.minimum((p * bins).astype(int), bins - 1)
    n = np.bincount(idx, minlength=bins).astype(float)
    sp = np.bincount(idx, weights=p, minlength=bins)
    sy = np.bincount(idx, weights=y, minlength=bins)
    keep = n > 0
    return float(np.sum(np.abs(sp[keep] - sy[keep])) / p.size)


def grid_scores(probability: np.ndarray, footprint: np.ndarray) -> dict[str, float | None]:
    """``brier``, ``log_loss``, ``auroc``, ``ece`` of a grid against its burning footprint."""
    y = np.asarray(footprint) > 0
    return {
        "brier": round(brier_score(probability, y), 8),
        "log_loss": round(log_loss(probability, y), 8),
        "auroc": None if (a := auroc(probability, y)) is None else round(a, 8),
        "ece": round(expected_calibration_error(probability, y), 8),
        "burning_cells": int(y.sum()),
    }


def rate(hits: int, n: int) -> float | None:
    """``hits / n``, None when ``n`` is 0."""
    return None if n == 0 else hits / n


def sensor_rates(readings: list[tuple[float, bool, bool]]) -> dict[str, Any]:
    """P_D and P_F of one sensor's ``(time, fire in view, detected)`` readings."""
    arr = np.array([(bool(v), bool(d)) for _, v, d in readings], dtype=bool).reshape(-1, 2)
    fire, det = arr[:, 0], arr[:, 1]
    return {
        "p_d": rate(int((fire & det).sum()), int(fire.sum())),
        "p_f": rate(int((~fire & det).sum()), int((~fire).sum())),
        "n_fire": int(fire.sum()),
        "n_clear": int((~fire).sum()),
    }


def _truth_at(fire_truth: list, time_s: float) -> dict:
    """The record (fire centres, or burning cells) at or before ``time_s`` (else the first)."""
    best = fire_truth[0][1] if fire_truth else {}
    for t, centres in fire_truth:
        if t > time_s + 1e-9:
            break
        best = centres
    return best


def _nearest(centres: dict, xy: np.ndarray, cells: dict | None = None) -> tuple[str | None, float]:
    """The burning fire nearest ``xy`` and its distance in match radii (module docstring).

    The distance to a fire is the smaller of ``|xy - centre| / MATCH_RADIUS_M`` and ``|xy -
    nearest burning cell| / FRONT_MATCH_RADIUS_M``: at most 1 for a match.
    """
    best, dist = None, math.inf
    for fid, c in centres.items():
        if c is None:
            continue
        d = float(np.hypot(*(np.asarray(c[:2]) - xy[:2]))) / MATCH_RADIUS_M
        burning = None if cells is None else cells.get(fid)
        if burning is not None and len(burning):
            gap = np.asarray(burning, np.float64) - np.asarray(xy[:2], np.float64)
            near = float(np.sqrt(np.min(np.einsum("ij,ij->i", gap, gap))))
            d = min(d, near / FRONT_MATCH_RADIUS_M)
        if d < dist:
            best, dist = fid, d
    return best, dist


def match_fire(
    fire_truth: list, fire_cells: list | None, time_s: float, xy: np.ndarray
) -> str | None:
    """The fire an estimate at ``xy`` (world m) at ``time_s`` belongs to, or None (false).

    ``fire_truth`` and ``fire_cells`` are the mission log's records (``fire_cells`` may be
    empty or None: then only the centres count). The nearest burning fire whose centre lies
    within ``MATCH_RADIUS_M``, or one of whose burning cells lies within
    ``FRONT_MATCH_RADIUS_M`` (module docstring).
    """
    cells = _truth_at(fire_cells, time_s) if fire_cells else None
    fid, dist = _nearest(_truth_at(fire_truth, time_s), np.asarray(xy, float), cells)
    return fid if dist <= 1.0 else None


def score(log) -> dict[str, Any]:
    """The metrics of a mission log (module docstring); JSON-ready."""
    s = log.scenario
    final_truth = _truth_at(log.fire_truth, log.sim_time_s)
    fires = []
    for f in s.world.fires:
        c = final_truth.get(f.id)
        fires.append(
            {
                "id": f.id,
                "position_m": [
                    round(float(v), 3)
                    for v in (c if c is not None else (*log.ignitions.get(f.id, f.position_m), 0.0))
                ],
                "start_s": f.start_s,
                "burning": c is not None,
            }
        )
    changes: dict[int, dict[str, float]] = {}
    for t, aid, st in log.status_changes:
        changes.setdefault(aid, {}).setdefault(st, t)
    alarms = []
    for aid, a in sorted(log.alarms.items()):
        t_last, mean, cov, _, _ = a.history[-1]
        mean = np.asarray(mean, float)
        cov = np.asarray(cov, float)
        matched = match_fire(log.fire_truth, log.fire_cells, t_last, mean)
        errors = []
        if matched is not None:
            for t, m_t, _, _, _ in a.history:
                c = _truth_at(log.fire_truth, t).get(matched)
                if c is not None:
                    errors.append(
                        [round(t, 3), round(float(np.hypot(*(np.asarray(m_t)[:2] - c[:2]))), 4)]
                    )
        status = a.status.value
        alarms.append(
            {
                "id": int(aid),
                "raised_s": round(float(a.raised_s), 3),
                "status": "pending" if status == "raised" else status,
                "status_s": changes.get(aid, {}).get(status),
                "position_m": [round(float(v), 4) for v in mean],
                "covariance_m2": [[round(float(v), 6) for v in row] for row in cov[:2, :2]],
                "matched_fire": matched,
                "error_m": errors,
                "sigma_m": [
                    round(float(np.sqrt(max(cov[0, 0], 0.0))), 4),
                    round(float(np.sqrt(max(cov[1, 1], 0.0))), 4),
                ],
            }
        )
    true_alarms = [a for a in alarms if a["matched_fire"] is not None]
    false_alarms = [a for a in alarms if a["matched_fire"] is None]
    confirmed = [a for a in true_alarms if a["status"] == "confirmed"]
    t_ignite = min((f.start_s for f in s.world.fires), default=0.0)
    first_alarm = min((a["raised_s"] for a in true_alarms), default=None)
    first_confirm = min(
        (a["status_s"] for a in confirmed if a["status_s"] is not None), default=None
    )
    final_errors = [a["error_m"][-1][1] for a in confirmed if a["error_m"]]
    confirmed_fires = {a["matched_fire"] for a in confirmed}
    missed = [f["id"] for f in fires if f["burning"] and f["id"] not in confirmed_fires]
    detection = {
        "time_to_first_alarm_s": None if first_alarm is None else round(first_alarm - t_ignite, 3),
        "time_to_confirm_s": None if first_confirm is None else round(first_confirm - t_ignite, 3),
        "final_error_m": max(final_errors) if final_errors else None,
        "false_alarms_raised": len(false_alarms),
        "false_alarms_discarded": sum(a["status"] == "discarded" for a in false_alarms),
        "false_alarms_confirmed": sum(a["status"] == "confirmed" for a in false_alarms),
        "false_alarms_pending": sum(a["status"] == "pending" for a in false_alarms),
        "missed_fires": len(missed),
        "missed_fire_ids": missed,
        "true_alarms_confirmed": len(confirmed),
    }
    nees = []
    for a in confirmed:
        c = _truth_at(log.fire_truth, log.alarms[a["id"]].history[-1][0]).get(a["matched_fire"])
        if c is None:
            continue
        e = np.asarray(a["position_m"][:2]) - np.asarray(c[:2])
        cov = np.asarray(a["covariance_m2"]) + _EPS * np.eye(2)
        nees.append(float(e @ np.linalg.solve(cov, e)))
    consistency = {
        "nees_mean": round(float(np.mean(nees)), 4) if nees else None,
        "nees": [round(v, 4) for v in nees],
        "dof": 2,
    }
    sensors = {k: sensor_rates(v) for k, v in log.readings.items() if v}
    return {
        "scenario": s.name,
        "seed": s.seed,
        "sim_time_s": round(log.sim_time_s, 3),
        "wall_time_s": round(log.wall_time_s, 3),
        "real_time_factor": round(log.sim_time_s / max(log.wall_time_s, 1e-9), 3),
        "fires": fires,
        "alarms": alarms,
        "alarms_raised": len(alarms),
        "detection": detection,
        "grid": grid_scores(log.final_probability, log.final_footprint),
        "sensors": sensors,
        "consistency": consistency,
        "network": {
            **log.network,
            "loss_rate": rate(log.network.get("lost", 0), log.network.get("sent", 0)),
        },
        "timings_s": {k: round(v, 3) for k, v in log.timings_s.items()},
    }


_EXPECTABLE = {
    "sim_time_s",
    "wall_time_s",
    "real_time_factor",
    "alarms_raised",
    *(
        f"detection.{k}"
        for k in (
            "time_to_first_alarm_s",
            "time_to_confirm_s",
            "final_error_m",
            "false_alarms_raised",
            "false_alarms_discarded",
            "false_alarms_confirmed",
            "false_alarms_pending",
            "missed_fires",
            "true_alarms_confirmed",
        )
    ),
    *(f"grid.{k}" for k in ("brier", "log_loss", "auroc", "ece", "burning_cells")),
    *(
        f"sensors.{s}.{k}"
        for s in ("uv", "ir", "visual")
        for k in ("p_d", "p_f", "n_fire", "n_clear")
    ),
    "consistency.nees_mean",
    *(f"network.{k}" for k in ("sent", "lost", "delivered", "loss_rate")),
}


def expectable(path: str) -> bool:
    """Whether ``path`` names a numeric metric of ``metrics.json`` (what ``expect:`` bounds)."""
    return path in _EXPECTABLE


#: Metrics that depend on the machine, not the scenario and seed (left out of comparisons).
MACHINE_DEPENDENT = ("wall_time_s", "real_time_factor", "timings_s")


def metric(metrics: dict, path: str) -> Any:
    """A metric by dotted path (``detection.final_error_m``); KeyError when absent."""
    node: Any = metrics
    for part in path.split("."):
        if isinstance(node, list):
            node = node[int(part)]
        else:
            node = node[part]
    return node


def check_expectations(metrics: dict, expect: dict) -> list[str]:
    """The expectations a run fails, each as a sentence (empty when all are met)."""
    failures = []
    for path, (lo, hi) in expect.items():
        try:
            value = metric(metrics, path)
        except (KeyError, IndexError, ValueError):
            failures.append(f"{path}: no such metric")
            continue
        if value is None:
            failures.append(f"{path}: null (not measured in this run), expected in [{lo}, {hi}]")
            continue
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            failures.append(f"{path} = {value}, expected in [{lo}, {hi}]")
    return failures
