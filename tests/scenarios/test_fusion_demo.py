"""The paper's field in miniature (section 4) and the demo's determinism."""

import json

import numpy as np
import pytest

from scenarios import DemoConfig, run_demo


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    return run_demo(DemoConfig(seed=7), out), out


def _with_truth(alarms):
    return [a for a in alarms if a["contains_truth"]]


def test_sweep_raises_an_alarm_containing_the_fire(demo):
    report, _ = demo
    assert report["fire_sensor_readings"] > 1500
    (alarm,) = _with_truth(report["alarms_after_sweep"])
    assert alarm["status"] in ("raised", "confirmed")
    assert alarm["error_to_truth_m"] < 10.0


def test_camera_images_shrink_the_alarm_and_confirm_it(demo):
    report, _ = demo
    (before,) = _with_truth(report["alarms_after_sweep"])
    (after,) = _with_truth(report["alarms_after_cameras"])
    assert after["id"] == before["id"]
    assert after["status"] == "confirmed"
    assert np.trace(after["covariance_xy_m2"]) < 0.2 * np.trace(before["covariance_xy_m2"])
    assert after["error_to_truth_m"] < 2.0
    # every alarm without the fire ends discarded
    others = [a for a in report["alarms_after_cameras"] if not a["contains_truth"]]
    assert all(a["status"] == "discarded" for a in others)


def test_outputs_written(demo):
    report, out = demo
    assert json.loads((out / "report.json").read_text()) == json.loads(json.dumps(report))
    for name in ("grid_1_after_sweep.png", "grid_2_after_cameras.png", "grid.npz"):
        assert (out / name).stat().st_size > 1000
    assert not list(out.glob("*.tmp*"))


def test_same_seed_same_metrics_other_seed_other_metrics(demo):
    report, _ = demo
    again = run_demo(DemoConfig(seed=7), None)
    assert json.dumps(again, sort_keys=True) == json.dumps(report, sort_keys=True)
    other = run_demo(DemoConfig(seed=8), None)
    assert other["truth"] != report["truth"]
