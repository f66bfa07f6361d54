"""Campaigns on a local Dask cluster: retries, reported failures, aggregation, t quantiles."""

import os
from pathlib import Path

import cloudpickle
import numpy as np
import pytest

import tests.scenarios.sweep_fakes as fakes
from scenarios.spec import ScenarioError
from scenarios.sweep import (
    parse_params,
    parse_seeds,
    run_sweep,
    summarise,
    t_quantile_975,
    write_sweep,
)


def test_t_quantiles_match_the_tables():
    for dof, ref in ((1, 12.7062), (2, 4.3027), (5, 2.5706), (9, 2.2622), (30, 2.0423)):
        assert t_quantile_975(dof) == pytest.approx(ref, abs=2e-4)
    # both sides of the switch to the Cornish-Fisher expansion (tables: 1.96234, 1.96232)
    assert t_quantile_975(1000) == pytest.approx(1.962339, abs=2e-6)
    assert t_quantile_975(1001) == pytest.approx(1.962336, abs=2e-6)


def test_summary_interval_covers_the_mean_at_its_rate():
    """Coverage of the 95 % t interval, 2000 samples of n = 5 normals: 95 % +- 1.6 pts (99.9 %)."""
    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(2000):
        lo, hi = summarise(rng.normal(3.0, 2.0, 5))["ci95"]
        hits += lo <= 3.0 <= hi
    assert abs(hits / 2000 - 0.95) <= 3.29 * (0.95 * 0.05 / 2000) ** 0.5
    one = summarise([None, 1.0])
    assert one["n"] == 1 and one["missing"] == 1 and summarise([])["mean"] is None
    # a 0/1 metric gets Wilson's interval: inside [0, 1], and not zero-width when all agree
    lo, hi = summarise([1.0] * 10, binary=True)["ci95"]
    assert 0.0 < lo < 1.0 and hi == pytest.approx(1.0)


def test_parsing_and_bad_parameters():
    assert parse_seeds("2:5") == [2, 3, 4] and parse_seeds("1,7") == [1, 7]
    with pytest.raises(ScenarioError, match="--seeds"):
        parse_seeds("a:b")
    with pytest.raises(ScenarioError, match="listed twice"):
        parse_seeds("1,1")
    with pytest.raises(ScenarioError, match="--workers"):
        run_sweep("paper_field_test", [0], {}, quick=True, workers=0)
    assert parse_params(["mission.spacing_m=20,30.5", "network.loss=0"]) == {
        "mission.spacing_m": [20, 30.5],
        "network.loss": [0],
    }
    with pytest.raises(ScenarioError, match="KEY=V1"):
        parse_params(["spacing"])
    # an invalid combination fails before any worker starts, naming the field
    with pytest.raises(ScenarioError, match=r"mission\.spacing_m: must be > 0"):
        run_sweep("paper_field_test", [0], {"mission.spacing_m": [-1]}, quick=True)


def test_local_cluster_retries_reports_failures_and_aggregates(tmp_path, monkeypatch):
    monkeypatch.setenv("FIREBENCH_FAKE_MARKER", str(tmp_path / "marker"))
    cloudpickle.register_pickle_by_value(fakes)  # workers need not import the tests
    try:
        result = run_sweep(
            "paper_field_test",
            [0, 1, 2, 3],
            {"network.loss": [0.0, 0.2]},
            quick=True,
            workers=2,
            retries=1,
            run_fn=fakes.fake_run,
        )
    finally:
        cloudpickle.unregister_pickle_by_value(fakes)
    assert len(result["runs"]) == 8
    # seed 1 fails once per combination and is retried; seed 3 always fails and is reported
    failed = sorted((f["params"]["network.loss"], f["seed"]) for f in result["failures"])
    assert failed == [(0.0, 3), (0.2, 3)]
    assert all("always fails" in f["error"] for f in result["failures"])
    for row in result["table"]:
        st = row["metrics"]["detection.final_error_m"]
        assert row["failed"] == 1 and st["n"] == 3
        loss = row["params"]["network.loss"]
        assert st["mean"] == pytest.approx(np.mean([loss + s for s in (0, 1, 2)]))
    write_sweep(result, tmp_path / "out")
    for name in ("sweep.json", "sweep.csv", "sweep.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0
    assert Path(os.environ["FIREBENCH_FAKE_MARKER"] + ".0.0").exists()


def test_a_real_run_on_a_local_cluster_worker(gl_backend):
    """One quick mission rendered in a Dask worker process gives the metrics of a local run."""
    from scenarios.runner import prepare, run_scenario
    from scenarios.scoring import metric
    from scenarios.sweep import SWEEP_METRICS

    result = run_sweep("lossy_network", [7], {}, quick=True, workers=1, retries=0)
    assert result["failures"] == []
    (run,) = result["runs"]
    local, _ = run_scenario(prepare("lossy_network", quick=True), None)
    for m in SWEEP_METRICS:
        if m in ("real_time_factor",):
            continue
        try:
            expected = metric(local, m)
        except KeyError:
            expected = None
        expected = None if expected is None else float(expected)
        assert run["metrics"][m] == expected, m
