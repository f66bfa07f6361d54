"""Running scenarios: bundled files, one run, golden-metric regression.

* :func:`bundled`: the scenario files shipped in ``scenarios/`` (``*.yaml``), by name;
* :func:`find_scenario`: a bundled name or a path to a file;
* :func:`run_scenario`: load, fly (:func:`scenarios.mission.run_mission`), score
  (:func:`scenarios.scoring.score`), check the expected bounds, write ``metrics.json`` and the
  report;
* :func:`compare` and :func:`golden_path`: a run's metrics against the golden ones in
  ``scenarios/golden/<name>.json`` (quick mode; ``<name>.full.json`` for full runs) within
  per-metric tolerances (:data:`TOLERANCES`); ``firebench regress`` (:mod:`scenarios.cli`)
  and ``tests/scenarios/test_bundled_scenarios.py`` use them.

The same scenario and seed on the same machine give the same metrics (every random stream is
spawned from the seed; the simulation is deterministic), so the golden comparison is exact up
to the tolerances, which exist for other machines (floating-point and OpenGL rasterisation
differences move a pixel here and there).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

from scenarios.spec import Scenario, ScenarioError, file_problem, load_scenario, show_path

SCENARIO_DIR = Path(__file__).parent
GOLDEN_DIR = SCENARIO_DIR / "golden"

#: Metrics compared by ``firebench regress``, with their absolute tolerances.
TOLERANCES: dict[str, float] = {
    "alarms_raised": 0,
    "detection.false_alarms_raised": 0,
    "detection.false_alarms_discarded": 0,
    "detection.false_alarms_pending": 0,
    "detection.missed_fires": 0,
    "detection.true_alarms_confirmed": 0,
    "detection.time_to_first_alarm_s": 10.0,
    "detection.time_to_confirm_s": 20.0,
    "detection.final_error_m": 1.0,
    "grid.brier": 2e-4,
    "grid.auroc": 0.05,
    "grid.ece": 2e-3,
    "consistency.nees_mean": 3.0,
    "sensors.uv.p_d": 0.1,
    "sensors.uv.p_f": 0.05,
    "sensors.ir.p_d": 0.1,
    "sensors.ir.p_f": 0.1,
}


def bundled() -> dict[str, Path]:
    """The bundled scenario files by name (file stem)."""
    return {p.stem: p for p in sorted(SCENARIO_DIR.glob("*.yaml"))}


def find_scenario(name_or_path: str) -> Path:
    """A bundled scenario's file, or the given path.

    Raises:
        ScenarioError: neither a bundled name nor an existing file (lists the bundled ones).
    """
    files = bundled()
    if name_or_path in files:
        return files[name_or_path]
    p = Path(name_or_path)
    why = file_problem(p)
    if why is None:
        return p
    if why.startswith("cannot"):
        raise ScenarioError(f"{show_path(p)}: {why}")
    raise ScenarioError(
        f"{show_path(p)}: no such scenario file or bundled scenario (bundled: {', '.join(files)})"
    )


def prepare(name_or_path: str, *, seed: int | None = None, quick: bool = False) -> Scenario:
    """Load and validate a scenario, with the seed overridden when given."""
    s = load_scenario(find_scenario(name_or_path), quick=quick)
    if seed is not None:
        if seed < 0:
            raise ScenarioError(f"--seed: must be >= 0, got {seed}")
        s = dataclasses.replace(s, seed=seed)
    return s


def run_scenario(
    s: Scenario,
    out: Path | None,
    *,
    segmenter: str | None = None,
    fuser: str | None = None,
    dataset: bool = False,
    report: bool = True,
    progress: Callable[[float, float], None] | None = None,
    snapshot_times_s: tuple[float, ...] = (),
) -> tuple[dict[str, Any], list[str]]:
    """Fly, score and check one scenario; write its outputs into ``out`` (when given).

    Returns:
        ``(metrics, failures)``: the metrics and the expectations not met (empty: all met).
    """
    from scenarios.mission import run_mission
    from scenarios.scoring import check_expectations, score

    log = run_mission(
        s,
        segmenter=segmenter,
        fuser=fuser,
        progress=progress,
        dataset=dataset,
        snapshot_times_s=snapshot_times_s,
        media=out is not None and report,
    )
    metrics = score(log)
    failures = check_expectations(metrics, s.expect)
    metrics["expectations"] = {"met": not failures, "failures": failures}
    if out is not None:
        from scenarios.report import write_run

        write_run(log, metrics, failures, Path(out), report=report)
    return metrics, failures


def compare(golden: dict, new: dict, tolerances: dict[str, float] = TOLERANCES) -> list[dict]:
    """Rows ``{metric, old, new, tolerance, ok}`` for every compared metric."""
    from scenarios.scoring import metric

    rows = []
    for path, tol in tolerances.items():
        try:
            old = metric(golden, path)
        except (KeyError, IndexError):
            old = None
        try:
            val = metric(new, path)
        except (KeyError, IndexError):
            val = None
        if old is None and val is None:
            continue
        ok = (old is None) == (val is None) and (old is None or abs(val - old) <= tol + 1e-12)
        rows.append({"metric": path, "old": old, "new": val, "tolerance": tol, "ok": bool(ok)})
    return rows


def golden_path(name: str, *, full: bool = False) -> Path:
    """Where a scenario's golden metrics live (quick mode; ``full``: full runs, kept apart)."""
    return GOLDEN_DIR / f"{name}{'.full' if full else ''}.json"
