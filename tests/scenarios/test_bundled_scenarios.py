"""Every bundled scenario end to end in quick mode: render, sense, segment, fuse, score.

Each run must meet the scenario's own expected bounds and match its golden metrics
(``scenarios/golden/<name>.json``) within :data:`scenarios.runner.TOLERANCES`, as
``firebench regress`` does, so a drifting metric fails CI; the paper's experiment is also run
twice to show that the same scenario and seed give the same metrics.
"""

import json

import numpy as np
import pytest

from scenarios.runner import bundled, compare, golden_path, prepare, run_scenario
from scenarios.scoring import MACHINE_DEPENDENT


@pytest.mark.parametrize("name", sorted(bundled()))
def test_bundled_scenario_meets_its_expected_bounds(name, gl_backend, tmp_path):
    s = prepare(name, quick=True)
    metrics, failures = run_scenario(s, tmp_path)
    assert failures == [], failures
    on_disk = json.loads((tmp_path / "metrics.json").read_text())
    assert on_disk["scenario"] == name and on_disk["expectations"]["met"]
    for f in ("report.html", "flight_paths.png", "grid_00.png"):
        assert (tmp_path / f).stat().st_size > 0
    assert metrics["sim_time_s"] > 0
    golden = json.loads(golden_path(name).read_text())
    drifted = [row for row in compare(golden, metrics) if not row["ok"]]
    assert drifted == [], f"{name}: metrics off their goldens (firebench regress): {drifted}"


def test_same_seed_same_metrics_and_the_dataset_export(gl_backend, tmp_path):
    """Twice the same run (the second exporting the dataset, which draws nothing random)."""
    s = prepare("paper_field_test", quick=True)
    a, _ = run_scenario(s, None)
    b, _ = run_scenario(s, tmp_path, dataset=True, report=False)
    for key in MACHINE_DEPENDENT:
        a.pop(key), b.pop(key)
    assert a == b
    index = json.loads((tmp_path / "dataset" / "index.json").read_text())
    frames = index["frames"]
    assert len(frames) == a["sensors"]["ir"]["n_fire"] + a["sensors"]["ir"]["n_clear"]
    first = frames[0]
    arrays = np.load(tmp_path / "dataset" / first["arrays"])
    k = first["intrinsics"]
    assert arrays["truth"].shape == arrays["depth_m"].shape == (k["height"], k["width"])
    assert arrays["raw"].dtype == np.uint16
    assert np.asarray(first["pose_estimate"]["covariance"]).shape == (6, 6)
    assert (tmp_path / "dataset" / first["mask"]).is_file()
