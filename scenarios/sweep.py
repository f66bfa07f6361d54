"""Campaigns: many independent runs of a scenario on Dask distributed (``firebench sweep``).

``firebench sweep SCENARIO --seeds 0:100 --param mission.spacing_m=20,30`` runs the scenario
for every seed and every combination of parameter values (dotted paths into the scenario,
:func:`scenarios.spec.with_overrides`), each run a task on a Dask cluster: a
``distributed.LocalCluster`` of worker *processes* by default (each opens its own OpenGL
context), or an existing cluster with ``--scheduler ADDRESS``. Every combination is validated
before anything is submitted, so a bad ``--param`` fails at once and names the field.

A run that raises is retried (``retries`` times, by Dask); one that still fails is reported
with its error in the table and in ``sweep.json``, never silently dropped. The results
aggregate per combination into the mean, the standard deviation and a 95 % confidence
interval of every numeric metric (Student's t on the seeds' values), written as
``sweep.json``, ``sweep.csv`` and ``sweep.png``.
"""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from scenarios.errors import RunFailure
from scenarios.spec import ScenarioError
from scenarios.strict_yaml import YamlInputError, excerpt, load_yaml_text

#: Metrics aggregated by a sweep (dotted paths into metrics.json).
SWEEP_METRICS = (
    "alarms_raised",
    "detection.time_to_first_alarm_s",
    "detection.time_to_confirm_s",
    "detection.final_error_m",
    "detection.false_alarms_raised",
    "detection.false_alarms_confirmed",
    "detection.missed_fires",
    "grid.brier",
    "grid.auroc",
    "consistency.nees_mean",
    "sim_time_s",
    "real_time_factor",
    "expectations.met",
)


_BINARY = {"expectations.met"}


MAX_SEEDS = 100_000
"""Most seeds in one campaign (a work-size limit)."""


def parse_seeds(text: str) -> list[int]:
    """``"0:100"`` (start inclusive, stop exclusive), ``"3"`` or ``"1,4,9"`` to seeds."""
    shown = text if len(text) <= 40 else text[:37] + "..."
    bad = ScenarioError(f"--seeds: need START:STOP or a comma list, got {shown!r}")
    items = text.split(":") if ":" in text else text.split(",")
    if ":" in text and len(items) != 2:
        raise bad
    if len(items) > MAX_SEEDS or any(len(v.strip()) > 19 for v in items):
        raise ScenarioError(
            f"--seeds: more than the {MAX_SEEDS} seeds of one campaign, or a "
            f"seed above 2**63 - 1: {shown!r}"
        )
    try:
        values = [int(v) for v in items]
    except ValueError:
        raise bad from None
    if ":" in text:
        if values[1] - values[0] > MAX_SEEDS:
            raise ScenarioError(
                f"--seeds: {values[1] - values[0]} seeds, more than the {MAX_SEEDS} of one campaign"
            )
        seeds = list(range(values[0], values[1]))
    else:
        seeds = values
    if not seeds:
        raise ScenarioError(f"--seeds: {shown!r} holds no seed (START:STOP needs STOP > START)")
    if min(seeds) < 0:
        raise ScenarioError(f"--seeds: seeds must be >= 0, got {shown!r}")
    if len(set(seeds)) != len(seeds):
        raise ScenarioError(f"--seeds: a seed listed twice is not an independent run: {shown!r}")
    return seeds


SCHEDULER_TIMEOUT_S = 20.0
"""How long to wait for an existing Dask scheduler to answer, seconds."""


def parse_params(items: Sequence[str]) -> dict[str, list[Any]]:
    """``["mission.spacing_m=20,30"]`` to ``{"mission.spacing_m": [20, 30]}`` (YAML scalars)."""
    out: dict[str, list[Any]] = {}
    for item in items:
        if "=" not in item:
            raise ScenarioError(f"--param: need KEY=V1,V2,..., got {excerpt(item)}")
        key, values = item.split("=", 1)
        key = key.strip()
        if key in out:
            raise ScenarioError(f"--param {excerpt(key)}: given twice; list its values once")
        try:
            out[key] = [load_yaml_text(v, f"--param {key}") for v in values.split(",")]
        except YamlInputError as exc:
            raise ScenarioError(str(exc)) from None
    return out


def t_quantile_975(dof: int) -> float:
    """The 97.5 % quantile of Student's t with ``dof`` degrees of freedom (bisection on the CDF).

    The CDF is integrated numerically (Simpson's rule on the density) up to 1000 degrees of
    freedom, beyond which a Cornish-Fisher expansion takes over; accurate to ~1e-6, e.g.
    12.706 for 1, 2.262 for 9, 1.962 for 1001, 1.960 in the limit.
    """
    if dof < 1:
        raise ValueError(f"dof: must be >= 1, got {dof}")
    if dof > 1000:  # Cornish-Fisher expansion about the normal quantile (error < 1e-9 here)
        z = 1.959963984540054
        return z + (z**3 + z) / (4 * dof) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * dof**2)
    c = math.exp(math.lgamma((dof + 1) / 2) - math.lgamma(dof / 2)) / math.sqrt(dof * math.pi)

    def cdf_above_zero(x: float) -> float:  # P(0 < T < x)
        n = 2000
        xs = np.linspace(0.0, x, n + 1)
        f = c * (1.0 + xs**2 / dof) ** (-(dof + 1) / 2)
        return float((x / n / 3.0) * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum()))

    lo, hi = 0.0, 100.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if cdf_above_zero(mid) < 0.475:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def summarise(values: Sequence[float], *, binary: bool = False) -> dict[str, Any]:
    """Mean, standard deviation, 95 % CI and n of the finite values; ``missing`` counts None.

    The interval is Student's t on the mean, or Wilson's score interval for a ``binary``
    (0/1) metric, which stays inside [0, 1] and keeps a width when every run agrees. A metric
    that a run did not measure (None: e.g. ``final_error_m`` when no fire was confirmed) is
    left out of the mean and counted in ``missing``, so the mean is over the runs that
    measured it.
    """
    from sensors.calibration import wilson_interval

    missing = sum(x is None for x in values)
    v = np.array([float(x) for x in values if x is not None and np.isfinite(float(x))])
    if v.size == 0:
        return {"mean": None, "std": None, "ci95": None, "n": 0, "missing": missing}
    if binary:
        hits = round(float(v.sum()))
        lo, hi = wilson_interval(hits, int(v.size))
        sd = float(v.std(ddof=1)) if v.size > 1 else None
        return {
            "mean": float(v.mean()),
            "std": sd,
            "ci95": [lo, hi],
            "n": int(v.size),
            "missing": missing,
        }
    mean = float(v.mean())
    if v.size == 1:
        return {"mean": mean, "std": None, "ci95": None, "n": 1, "missing": missing}
    sd = float(v.std(ddof=1))
    half = t_quantile_975(v.size - 1) * sd / math.sqrt(v.size)
    return {
        "mean": mean,
        "std": sd,
        "ci95": [mean - half, mean + half],
        "n": int(v.size),
        "missing": missing,
    }


def one_run(path: str, quick: bool, seed: int, overrides: dict[str, Any]) -> dict[str, Any]:
    """One run of a sweep (a Dask task): the scenario with the overrides and seed; its metrics."""
    import dataclasses

    from scenarios.runner import prepare, run_scenario
    from scenarios.spec import with_overrides

    s = prepare(path, quick=quick)
    if overrides:
        s = with_overrides(s, overrides)
    s = dataclasses.replace(s, seed=seed)
    metrics, _ = run_scenario(s, None)
    return metrics


def run_tasks(
    tasks: Sequence[tuple],
    run_fn: Callable[..., Any],
    *,
    scheduler: str | None = None,
    workers: int = 2,
    retries: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> list[tuple[bool, Any]]:
    """``run_fn(*task)`` for every task on Dask; ``(True, result)`` or ``(False, error)`` each.

    A local cluster of ``workers`` single-threaded worker *processes* (each its own OpenGL
    context) unless ``scheduler`` names an existing one; its dashboard takes a free port, so
    two campaigns on one machine do not collide. A task that raises is retried
    ``retries`` times by Dask; one that still fails comes back as ``(False, "Type: message")``,
    in the order of ``tasks``, never dropped.
    """
    from distributed import Client, LocalCluster, as_completed

    if workers < 1:
        raise ScenarioError(f"--workers: need at least 1, got {workers}")
    if retries < 0:
        raise ScenarioError(f"--retries: need 0 or more, got {retries}")
    cluster = None
    client = None
    out: list[tuple[bool, Any] | None] = [None] * len(tasks)
    try:
        if scheduler is None:
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0"
            )
        if scheduler is None:
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
            except (OSError, ValueError, TypeError) as exc:  # OSError covers timeouts
                raise ScenarioError(
                    f"--scheduler {scheduler}: cannot connect: {type(exc).__name__}: {exc}"
                ) from None
        futures = {
            client.submit(run_fn, *task, retries=retries, pure=False): i
            for i, task in enumerate(tasks)
        }
        for done, fut in enumerate(as_completed(list(futures)), start=1):
            try:
                out[futures[fut]] = (True, fut.result())
            except Exception as exc:  # reported, never dropped
                out[futures[fut]] = (False, RunFailure(exc))
            if progress is not None:
                progress(done, len(futures))
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    return [o if o is not None else (False, "not run") for o in out]


def _value(metrics: dict, path: str) -> Any:
    from scenarios.scoring import metric

    try:
        v = metric(metrics, path)
    except (KeyError, IndexError):
        return None
    return float(v) if isinstance(v, bool | int | float) else None


def run_sweep(
    scenario: str,
    seeds: Sequence[int],
    params: dict[str, list[Any]],
    *,
    quick: bool = False,
    scheduler: str | None = None,
    workers: int = 2,
    retries: int = 1,
    run_fn: Callable[..., dict] = one_run,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Run the campaign on Dask and aggregate it (module docstring)."""
    from scenarios.runner import find_scenario, prepare
    from scenarios.spec import with_overrides

    path = str(find_scenario(scenario))
    keys = list(params)
    n_combos = math.prod(len(v) for v in params.values())
    if n_combos * len(seeds) > MAX_SEEDS:
        raise ScenarioError(
            f"--param x --seeds: {n_combos} combinations x {len(seeds)} seeds is more than the "
            f"{MAX_SEEDS} runs of one campaign"
        )
    combos = [dict(zip(keys, vals, strict=True)) for vals in itertools.product(*params.values())]
    base = prepare(path, quick=quick)
    for combo in combos:  # fail now, naming the field, not in a worker
        if combo:
            with_overrides(base, combo)
    tasks = [(ci, int(seed)) for ci in range(len(combos)) for seed in seeds]
    runs: list[dict[str, Any]] = []
    outcomes = run_tasks(
        [(path, quick, seed, combos[ci]) for ci, seed in tasks],
        run_fn,
        scheduler=scheduler,
        workers=workers,
        retries=retries,
        progress=progress,
    )
    for (ci, seed), (ok, value) in zip(tasks, outcomes, strict=True):
        row: dict[str, Any] = {"combo": ci, "params": combos[ci], "seed": seed, "ok": ok}
        if ok:
            row["metrics"] = {m: _value(value, m) for m in SWEEP_METRICS}
        else:
            row["error"] = str(value)
            row["input_error"] = bool(getattr(value, "input_error", False))
        runs.append(row)
    runs.sort(key=lambda r: (r["combo"], r["seed"]))
    table = []
    for ci, combo in enumerate(combos):
        mine = [r for r in runs if r["combo"] == ci]
        good = [r for r in mine if r["ok"]]
        table.append(
            {
                "params": combo,
                "runs": len(mine),
                "failed": len(mine) - len(good),
                "metrics": {
                    m: summarise([r["metrics"][m] for r in good], binary=m in _BINARY)
                    for m in SWEEP_METRICS
                },
            }
        )
    return {
        "scenario": base.name,
        "quick": quick,
        "seeds": list(seeds),
        "params": params,
        "runs": runs,
        "failures": [r for r in runs if not r["ok"]],
        "table": table,
    }


def write_sweep(result: dict[str, Any], out: Path) -> None:
    """``sweep.json``, ``sweep.csv`` and ``sweep.png`` into ``out``."""
    from scenarios.output import write_json

    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "sweep.json", result)
    tmp = out / "sweep.csv.tmp"
    with tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "params",
                "runs",
                "failed",
                "metric",
                "mean",
                "std",
                "ci95_lo",
                "ci95_hi",
                "n",
                "missing",
            ]
        )
        for row in result["table"]:
            for m, st in row["metrics"].items():
                ci = st["ci95"] or [None, None]
                w.writerow(
                    [
                        row["params"],
                        row["runs"],
                        row["failed"],
                        m,
                        st["mean"],
                        st["std"],
                        *ci,
                        st["n"],
                        st["missing"],
                    ]
                )
    tmp.replace(out / "sweep.csv")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = [
        "detection.final_error_m",
        "detection.time_to_confirm_s",
        "grid.auroc",
        "expectations.met",
    ]
    fig, axes = plt.subplots(1, len(shown), figsize=(4 * len(shown), 3.5))
    labels = [
        ", ".join(f"{k}={v}" for k, v in r["params"].items()) or "default" for r in result["table"]
    ]
    for ax, m in zip(axes, shown, strict=True):
        means, errs = [], []
        for r in result["table"]:
            st = r["metrics"][m]
            means.append(np.nan if st["mean"] is None else st["mean"])
            errs.append(0.0 if st["ci95"] is None else st["ci95"][1] - st["mean"])
        ax.errorbar(range(len(means)), means, yerr=errs, fmt="o", capsize=4)
        ax.set_xticks(range(len(means)), labels, rotation=30, ha="right", fontsize=7)
        ax.set_title(m, fontsize=9)
    fig.suptitle(f"{result['scenario']}: mean and 95 % CI over {len(result['seeds'])} seeds")
    fig.tight_layout()
    fig.savefig(out / "sweep.tmp.png", dpi=90)
    plt.close(fig)
    (out / "sweep.tmp.png").replace(out / "sweep.png")
