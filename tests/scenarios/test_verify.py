"""Claims over seeds: the schema, the decision rule, the Dask runs and the outputs."""

import json
import math
from pathlib import Path

import cloudpickle
import pytest
import yaml

from scenarios import cli
from scenarios.runner import find_scenario
from scenarios.spec import ClaimSpec, ScenarioError, scenario_from_dict
from scenarios.verify import evaluate_claims, run_verify, write_verify
from tests.scenarios import verify_fakes as fakes

_Z = 1.959963984540054


def _wilson_by_quadratic(k: int, n: int) -> tuple[float, float]:
    """Reference: the Wilson interval as the roots in p of (k/n - p)^2 = z^2 p (1 - p) / n."""
    ph = k / n
    a = 1.0 + _Z * _Z / n
    b = -(2.0 * ph + _Z * _Z / n)
    c = ph * ph
    disc = math.sqrt(max(b * b - 4.0 * a * c, 0.0))
    return (-b - disc) / (2.0 * a), (-b + disc) / (2.0 * a)


def _bundled_data(name: str) -> dict:
    return yaml.safe_load(find_scenario(name).read_text())


def _outcomes(values: list[float | None]) -> list[tuple[bool, dict]]:
    return [(True, {"detection": {"final_error_m": v, "missed_fires": 0}}) for v in values]


def test_rates_and_intervals_match_the_quadratic_reference():
    claim = ClaimSpec("within 3 m", {"detection.final_error_m": (None, 3.0)}, at_least=0.5)
    values = [1.0, 2.0, 4.0, None, 3.0, 0.5, 7.0, 2.9, 3.1, 1.5]  # 6 of 10 within 3 m
    (r,) = evaluate_claims([claim], list(range(10)), _outcomes(values))
    assert (r["k"], r["n"], r["rate"]) == (6, 10, 0.6)
    assert r["ci95"] == pytest.approx(_wilson_by_quadratic(6, 10), abs=1e-12)
    assert r["seeds_without"] == [2, 3, 6, 8]  # the null (not measured) counts against it
    assert r["ci95"][0] == pytest.approx(0.3127, abs=1e-4)  # below 0.5: not demonstrated
    assert r["passed"] is False


@pytest.mark.parametrize(
    ("n", "at_least_ok", "at_least_bad", "at_most_ok", "at_most_bad"),
    [(20, 0.83, 0.84, 0.17, 0.16), (30, 0.88, 0.89, 0.12, 0.11)],
)
def test_the_decision_rule_at_its_limits(n, at_least_ok, at_least_bad, at_most_ok, at_most_bad):
    """All n seeds show the event (or none): the strongest claims n seeds can demonstrate."""
    seeds = list(range(n))
    all_in = _outcomes([1.0] * n)
    lo, _ = _wilson_by_quadratic(n, n)
    assert at_least_ok <= lo < at_least_bad
    within = {"detection.final_error_m": (None, 3.0)}
    for bound, expected in ((at_least_ok, True), (at_least_bad, False)):
        (r,) = evaluate_claims([ClaimSpec("c", within, at_least=bound)], seeds, all_in)
        assert r["passed"] is expected and r["k"] == n
    beyond = {"detection.final_error_m": (5.0, None)}  # no run shows it
    _, hi0 = _wilson_by_quadratic(0, n)
    assert at_most_bad < hi0 <= at_most_ok
    for bound, expected in ((at_most_ok, True), (at_most_bad, False)):
        (r,) = evaluate_claims([ClaimSpec("c", beyond, at_most=bound)], seeds, all_in)
        assert r["passed"] is expected and r["k"] == 0 and r["seeds_with"] == []


def test_the_documented_limits():
    """The strongest claims quoted in the docs (ClaimSpec, README): 20 and 30 seeds."""
    assert _wilson_by_quadratic(20, 20)[0] == pytest.approx(0.8389, abs=1e-4)
    assert _wilson_by_quadratic(0, 20)[1] == pytest.approx(0.1611, abs=1e-4)
    assert _wilson_by_quadratic(30, 30)[0] == pytest.approx(0.8865, abs=1e-4)
    assert _wilson_by_quadratic(0, 30)[1] == pytest.approx(0.1135, abs=1e-4)
    seeds = list(range(20))
    within = {"detection.final_error_m": (None, 3.0)}
    (r,) = evaluate_claims([ClaimSpec("c", within, at_least=0.83)], seeds, _outcomes([1.0] * 20))
    assert r["passed"]
    (r,) = evaluate_claims([ClaimSpec("c", within, at_most=0.17)], seeds, _outcomes([9.0] * 20))
    assert r["passed"]


def test_a_null_metric_counts_against_an_at_most_claim_too():
    seeds = list(range(20))
    large = ClaimSpec("large", {"detection.final_error_m": (5.0, None)}, at_most=0.17)
    (r,) = evaluate_claims([large], seeds, _outcomes([1.0] * 19 + [None]))
    assert (r["k"], r["seeds_with"], r["passed"]) == (1, [19], False)


def test_a_run_that_raised_counts_against_every_claim():
    seeds = list(range(20))
    outcomes = [*_outcomes([1.0] * 19), (False, "RuntimeError: boom")]
    good = ClaimSpec("good", {"detection.final_error_m": (None, 3.0)}, at_least=0.8)
    rare = ClaimSpec("rare", {"detection.final_error_m": (5.0, None)}, at_most=0.17)
    r_good, r_rare = evaluate_claims([good, rare], seeds, outcomes)
    assert (r_good["k"], r_good["seeds_without"], r_good["passed"]) == (19, [19], False)
    assert (r_rare["k"], r_rare["seeds_with"], r_rare["passed"]) == (1, [19], False)


@pytest.mark.parametrize(
    ("claim", "message"),
    [
        ({"name": "a", "when": {"alarms_raised": [1, None]}}, r"exactly one of at_least"),
        (
            {"name": "a", "when": {"alarms_raised": [1, None]}, "at_least": 0.5, "at_most": 0.9},
            r"exactly one of at_least",
        ),
        ({"name": "a", "when": {"alarms_raised": [1, None]}, "at_least": 1.5}, r"at_least: 1.5"),
        ({"name": "a", "when": {"alarms_raised": [1, None]}, "at_most": 0.0}, r"never reach"),
        ({"name": "a", "when": {"alarms_raised": [1, None]}, "at_least": 1.0}, r"never reach"),
        ({"name": "a", "when": {}, "at_least": 0.5}, r"claims\[0\]\.when: need at least one"),
        ({"name": "a", "when": {"nope.metric": [0, 1]}, "at_most": 0.5}, r"nope\.metric: not a"),
        ({"name": "a", "when": {"alarms_raised": [None, None]}, "at_most": 0.5}, r"both bounds"),
        ({"name": "a", "when": {"alarms_raised": [3, 1]}, "at_most": 0.5}, r"lower bound 3"),
        ({"name": " ", "when": {"alarms_raised": [1, 2]}, "at_most": 0.5}, r"non-empty name"),
        ({"name": "a", "when": {"alarms_raised": [1, 2]}, "at_most": 0.5, "x": 1}, r"unknown"),
    ],
)
def test_bad_claims_name_their_field(claim, message):
    data = _bundled_data("lossy_network")
    data["claims"] = [claim]
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict(data, source="s.yaml")
    data["claims"] = [
        {"name": "twice", "when": {"alarms_raised": [1, 2]}, "at_most": 0.5},
        {"name": "twice", "when": {"alarms_raised": [1, 2]}, "at_most": 0.5},
    ]
    with pytest.raises(ScenarioError, match=r"claims\[1\]\.name: 'twice' is claimed twice"):
        scenario_from_dict(data, source="s.yaml")


def test_every_bundled_scenario_states_valid_claims():
    from scenarios.runner import bundled, prepare

    for name in bundled():
        for quick in (False, True):
            s = prepare(name, quick=quick)
            assert s.claims, name
            assert {"detection.missed_fires"} <= {k for c in s.claims for k in c.when}, name


def test_verify_on_a_local_cluster_writes_its_outputs(tmp_path):
    cloudpickle.register_pickle_by_value(fakes)
    try:
        results = run_verify(
            ["paper_field_test", "lossy_network"],
            list(range(6)),
            quick=True,
            workers=2,
            retries=0,
            run_fn=fakes.fake_run,
        )
    finally:
        cloudpickle.unregister_pickle_by_value(fakes)
    pft, lossy = results
    assert pft["scenario"] == "paper_field_test" and pft["seeds"] == list(range(6))
    assert [r["seed"] for r in pft["runs"]] == list(range(6))
    assert pft["failed_runs"] == [] and lossy["failed_runs"] == [5]  # the fake's crash
    confirmed = next(c for c in pft["claims"] if c["name"] == "the fire is confirmed")
    assert confirmed["k"] == 4 and confirmed["seeds_without"] == [1, 4]  # the fake's misses
    assert confirmed["passed"] is False and pft["passed"] is False
    written = write_verify(results, tmp_path)
    assert written[-1] == tmp_path / "verify.json"
    summary = json.loads((tmp_path / "verify.json").read_text())
    assert summary == {
        "passed": False,
        "scenarios": [
            {"scenario": "paper_field_test", "passed": False, "folder": "paper_field_test"},
            {"scenario": "lossy_network", "passed": False, "folder": "lossy_network"},
        ],
    }
    on_disk = json.loads((tmp_path / "paper_field_test" / "verify.json").read_text())
    for c in on_disk["claims"]:
        assert set(c) >= {"name", "rate", "ci95", "bound", "passed"}
        assert len(c["ci95"]) == 2 and c["ci95"][0] <= c["rate"] <= c["ci95"][1]
    page = (tmp_path / "lossy_network" / "verify.html").read_text()
    assert "NOT verified" in page and "seed 5: RuntimeError" in page
    assert not list(Path(tmp_path).rglob("*.tmp"))
    one = tmp_path / "one"
    write_verify(results[:1], one)
    assert json.loads((one / "verify.json").read_text())["scenario"] == "paper_field_test"


def test_cli_prints_the_claims_and_exits_1_on_a_failed_claim(tmp_path, capsys, monkeypatch):
    import scenarios.verify as verify

    def canned(passed):
        claim = {
            "name": "the fire is confirmed",
            "when": {"detection.missed_fires": [0, 0]},
            "sense": ">=",
            "bound": 0.75,
            "k": 19 if passed else 12,
            "n": 20,
            "rate": 0.95 if passed else 0.6,
            "ci95": [0.764, 0.991] if passed else [0.387, 0.781],
            "passed": passed,
            "seeds_without": [4],
        }
        return [
            {
                "scenario": "s",
                "file": None,
                "quick": True,
                "seeds": list(range(20)),
                "passed": passed,
                "decision_rule": verify.DECISION_RULE,
                "claims": [claim],
                "expectations_met": 19,
                "failed_runs": [],
                "runs": [{"seed": i, "ok": True} for i in range(20)],
            }
        ]

    for passed, code in ((True, 0), (False, 1)):
        monkeypatch.setattr(verify, "run_verify", lambda *a, p=passed, **k: canned(p))
        out = tmp_path / str(passed)
        assert cli.main(["verify", "s", "--seeds", "0:20", "--quick", "--out", str(out)]) == code
        printed = capsys.readouterr().out
        assert "the fire is confirmed" in printed and ("pass" if passed else "FAIL") in printed
        assert json.loads((out / "verify.json").read_text())["passed"] is passed

    def crashed():  # a run that raised is a defect (exit 3), even where the claims pass
        result = canned(True)
        result[0]["runs"][3] = {"seed": 3, "ok": False, "error": "RuntimeError: boom"}
        return result

    monkeypatch.setattr(verify, "run_verify", lambda *a, **k: crashed())
    out = tmp_path / "crashed"
    assert cli.main(["verify", "s", "--seeds", "0:20", "--quick", "--out", str(out)]) == 3
    assert "FAILED run: seed 3: RuntimeError: boom" in capsys.readouterr().err
    assert (out / "verify.json").is_file()  # the campaign's results are still written

    def bad_seed():  # a seed whose input is bad (a fire on water, say) is exit 2, not a defect
        result = crashed()
        result[0]["runs"][3]["input_error"] = True
        return result

    monkeypatch.setattr(verify, "run_verify", lambda *a, **k: bad_seed())
    out = tmp_path / "bad_seed"
    assert cli.main(["verify", "s", "--seeds", "0:20", "--quick", "--out", str(out)]) == 2


def test_cli_exit_codes(tmp_path, capsys):
    data = _bundled_data("lossy_network")
    data.pop("claims")
    bare = tmp_path / "bare.yaml"
    bare.write_text(yaml.safe_dump(data))
    out = tmp_path / "v"
    assert cli.main(["verify", str(bare), "--seeds", "0:2", "--out", str(out)]) == 2
    assert "claims: the scenario states no claims" in capsys.readouterr().err
    assert cli.main(["verify", "lossy_network", "--seeds", "3:1", "--out", str(out)]) == 2
    assert "--seeds" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bare.yaml"]  # nothing written
    assert cli.main(["verify", "lossy_network", "--seeds", "0:2", "--out", str(tmp_path)]) == 2
    assert "files firebench did not write (bare.yaml)" in capsys.readouterr().err
