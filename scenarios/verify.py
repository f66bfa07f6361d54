"""Claims over seeds (``firebench verify``): what a scenario says happens, as demonstrated rates.

A scenario's ``expect:`` bounds judge one run; its ``claims:`` (:class:`scenarios.spec.
ClaimSpec`) judge many. ``firebench verify SCENARIO... --seeds 0:30`` runs every seed of every
scenario on Dask (the runs of :mod:`scenarios.sweep`: a local cluster of worker processes, or
``--scheduler ADDRESS``), then for each claim counts the seeds whose run shows the claim's
event, ``k`` of ``n``, and puts Wilson's 95 % score interval on the rate ``k / n``.

**The decision rule.** ``at_least: b`` passes when the interval's lower end is ``>= b``;
``at_most: b`` when its upper end is ``<= b``. A claim therefore passes only when the seeds
demonstrate it at 95 % confidence (a one-sided 97.5 % bound), which makes the rule
conservative: a chain whose true rate is exactly ``b`` fails it most of the time, and a claim
that is true but barely so needs many seeds. The strongest claims ``n`` seeds can demonstrate
are the Wilson ends of ``n/n`` and ``0/n``: lower end 0.8389 and upper end 0.1611 with 20
seeds (claims of 0.83 and 0.17 can pass), 0.8865 and 0.1135 with 30 (0.88 and 0.12). A run
that raised (after its retries), or whose metrics leave the event undecided (a null), counts
against the claim and is listed; a scenario verifies only when every claim passes.

Outputs (``--out DIR``): for one scenario ``DIR/verify.json`` and ``DIR/verify.html``; for
several, the same pair in ``DIR/<scenario>/`` and a summary ``DIR/verify.json`` (``passed``
and each scenario's verdict and folder). ``verify.json`` holds ``scenario``, ``seeds``,
``quick``, ``passed`` and ``claims``, a list of ``{name, when, sense, bound, k, n, rate,
ci95, passed}`` with ``seeds_without`` (an ``at_least`` claim: the seeds whose run did not
show the event) or ``seeds_with`` (an ``at_most`` claim: the seeds whose run showed it), and
``runs`` (each seed's metrics and expectation failures).
"""

from __future__ import annotations

import html
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from scenarios.spec import ClaimSpec, Scenario, ScenarioError

#: Metrics copied into ``verify.json``'s ``runs`` (to see why a seed went against a claim),
#: with every metric that a claim of the scenario names.
RUN_METRICS = (
    "alarms_raised",
    "detection.missed_fires",
    "detection.final_error_m",
    "detection.time_to_confirm_s",
    "detection.false_alarms_raised",
    "detection.false_alarms_confirmed",
    "detection.false_alarms_pending",
    "detection.true_alarms_confirmed",
    "grid.auroc",
    "consistency.nees_mean",
)

_FOLDER = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")

DECISION_RULE = (
    "at_least b passes when the lower end of the Wilson 95 % interval of the rate is >= b; "
    "at_most b when its upper end is <= b; a run that raised, or left a metric of the "
    "event unmeasured, counts against the claim"
)


def _missing(metrics: dict, path: str) -> bool:
    from scenarios.scoring import metric

    try:
        return metric(metrics, path) is None
    except (KeyError, IndexError, TypeError, ValueError):
        return True


def evaluate_claims(
    claims: Sequence[ClaimSpec], seeds: Sequence[int], outcomes: Sequence[tuple[bool, Any]]
) -> list[dict[str, Any]]:
    """Each claim's rate, interval and verdict over the runs (``(ok, metrics or error)``)."""
    from scenarios.scoring import check_expectations
    from sensors.calibration import wilson_interval

    if len(seeds) != len(outcomes):
        raise ValueError(f"outcomes: {len(outcomes)} for {len(seeds)} seeds")
    out = []
    for c in claims:
        shows = []
        for ok, value in outcomes:
            undecided = not ok or any(_missing(value, key) for key in c.when)
            if undecided:  # crashed, or a metric not measured: against the claim
                shows.append(c.at_most is not None)
            else:
                shows.append(not check_expectations(value, c.when))
        k, n = sum(shows), len(shows)
        lo, hi = wilson_interval(k, n)
        if c.at_least is not None:
            sense, bound, passed = ">=", c.at_least, lo >= c.at_least
            against = [s for s, e in zip(seeds, shows, strict=True) if not e]
        else:
            sense, bound, passed = "<=", c.at_most, hi <= c.at_most
            against = [s for s, e in zip(seeds, shows, strict=True) if e]
        out.append(
            {
                "name": c.name,
                "when": {key: list(b) for key, b in c.when.items()},
                "sense": sense,
                "bound": bound,
                "k": k,
                "n": n,
                "rate": k / n if n else None,
                "ci95": [lo, hi],
                "passed": bool(passed),
                "seeds_without" if sense == ">=" else "seeds_with": against,
            }
        )
    return out


def verify_result(
    s: Scenario, seeds: Sequence[int], quick: bool, outcomes: Sequence[tuple[bool, Any]]
) -> dict[str, Any]:
    """``verify.json``'s content for one scenario from its runs' outcomes."""
    from scenarios.sweep import _value

    claims = evaluate_claims(s.claims, seeds, outcomes)
    shown = list(dict.fromkeys([*RUN_METRICS, *(k for c in s.claims for k in c.when)]))
    runs = []
    for seed, (ok, value) in zip(seeds, outcomes, strict=True):
        row: dict[str, Any] = {"seed": int(seed), "ok": ok}
        if ok:
            row["metrics"] = {m: _value(value, m) for m in shown}
            row["expectations_met"] = bool(value.get("expectations", {}).get("met", False))
            row["expectation_failures"] = value.get("expectations", {}).get("failures", [])
        else:
            row["error"] = str(value)
            row["input_error"] = bool(getattr(value, "input_error", False))
        runs.append(row)
    return {
        "scenario": s.name,
        "file": s.source,
        "quick": quick,
        "seeds": [int(x) for x in seeds],
        "passed": all(c["passed"] for c in claims) and bool(claims),
        "decision_rule": DECISION_RULE,
        "claims": claims,
        "expectations_met": sum(bool(r.get("expectations_met")) for r in runs),
        "failed_runs": [r["seed"] for r in runs if not r["ok"]],
        "runs": runs,
    }


def run_verify(
    scenarios: Sequence[str],
    seeds: Sequence[int],
    *,
    quick: bool = False,
    scheduler: str | None = None,
    workers: int = 2,
    retries: int = 1,
    run_fn: Callable[..., dict] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Every seed of every scenario on one Dask cluster; one :func:`verify_result` each.

    Raises:
        ScenarioError: an unknown or invalid scenario, or one that states no claims (before
            anything runs).
    """
    from scenarios.runner import find_scenario, prepare
    from scenarios.sweep import one_run, run_tasks

    if not scenarios:
        raise ScenarioError("verify: name at least one scenario")
    if not seeds:
        raise ScenarioError("verify: --seeds: need at least one seed")
    paths = [str(find_scenario(name).resolve()) for name in scenarios]
    if len(set(paths)) != len(paths):
        raise ScenarioError(f"verify: a scenario file is named twice: {', '.join(scenarios)}")
    specs = [prepare(p, quick=quick) for p in paths]
    names = [s.name for s in specs]
    if len(set(names)) != len(names) or not all(_FOLDER.fullmatch(n) for n in names):
        raise ScenarioError(
            "verify: the scenarios' names must be distinct and folder-safe (letters, digits, "
            f"'_', '-', '.'; each gets its own output folder), got {', '.join(names)}"
        )
    for p, s in zip(paths, specs, strict=True):
        if not s.claims:
            raise ScenarioError(f"{p}: claims: the scenario states no claims to verify")
    tasks = [(p, quick, int(seed), {}) for p in paths for seed in seeds]
    outcomes = run_tasks(
        tasks,
        run_fn or one_run,
        scheduler=scheduler,
        workers=workers,
        retries=retries,
        progress=progress,
    )
    n = len(seeds)
    return [
        verify_result(s, seeds, quick, outcomes[i * n : (i + 1) * n]) for i, s in enumerate(specs)
    ]


def _html(r: dict[str, Any]) -> str:
    """A self-contained page: the claims' table and the seeds' events."""
    e = html.escape
    mode = "quick" if r["quick"] else "full"
    rows = []
    for c in r["claims"]:
        lo, hi = c["ci95"]
        verdict = "pass" if c["passed"] else "FAIL"
        colour = "#1a7f37" if c["passed"] else "#cf222e"
        event = ", ".join(
            f"{k} in [{'null' if b[0] is None else b[0]}, {'null' if b[1] is None else b[1]}]"
            for k, b in c["when"].items()
        )
        against = c.get("seeds_without", c.get("seeds_with", []))
        rows.append(
            f"<tr><td>{e(c['name'])}</td><td><code>{e(event)}</code></td>"
            f"<td>{c['k']}/{c['n']} = {c['rate']:.3f}</td><td>[{lo:.3f}, {hi:.3f}]</td>"
            f"<td>{c['sense']} {c['bound']:g}</td>"
            f"<td style='color:{colour};font-weight:bold'>{verdict}</td>"
            f"<td>{e(', '.join(map(str, against)) or '-')}</td></tr>"
        )
    failed = "".join(
        f"<li>seed {x['seed']}: {e(x['error'])}</li>" for x in r["runs"] if not x["ok"]
    )
    status = "verified" if r["passed"] else "NOT verified"
    return (
        "<!doctype html><html><head><meta charset='utf-8'>"
        f"<title>firebench verify: {e(r['scenario'])}</title><style>"
        "body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
        "td,th{border:1px solid #bbb;padding:4px 8px;text-align:left}</style></head><body>"
        f"<h1>{e(r['scenario'])}: {status}</h1>"
        f"<p>{len(r['seeds'])} seeds ({e(str(r['seeds'][0]))}..{e(str(r['seeds'][-1]))}), "
        f"{mode} mode; per-run expectations met in {r['expectations_met']} of "
        f"{len(r['seeds'])} runs.</p><p>Decision rule: {e(r['decision_rule'])}.</p>"
        "<table><tr><th>claim</th><th>per-run event</th><th>rate</th><th>Wilson 95 %</th>"
        "<th>bound</th><th>verdict</th><th>seeds against</th></tr>"
        + "".join(rows)
        + "</table>"
        + (f"<h2>Runs that raised</h2><ul>{failed}</ul>" if failed else "")
        + "</body></html>\n"
    )


def write_verify(results: Sequence[dict[str, Any]], out: Path) -> list[Path]:
    """``verify.json`` and ``verify.html`` (module docstring); the JSON files written."""
    from scenarios.output import write_json

    out = Path(out)
    written = []
    single = len(results) == 1
    for r in results:
        d = out if single else out / r["scenario"]
        d.mkdir(parents=True, exist_ok=True)
        write_json(d / "verify.json", r)
        tmp = d / "verify.html.tmp"
        tmp.write_text(_html(r))
        tmp.replace(d / "verify.html")
        written.append(d / "verify.json")
    if not single:
        summary = {
            "passed": all(r["passed"] for r in results),
            "scenarios": [
                {"scenario": r["scenario"], "passed": r["passed"], "folder": r["scenario"]}
                for r in results
            ],
        }
        write_json(out / "verify.json", summary)
        written.append(out / "verify.json")
    return written
