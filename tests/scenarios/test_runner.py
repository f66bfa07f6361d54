"""Golden-metric comparison and scenario lookup."""

from scenarios.runner import bundled, compare, find_scenario, golden_path


def test_compare_flags_only_metrics_outside_their_tolerance():
    golden = {"alarms_raised": 2, "detection": {"final_error_m": 1.0, "missed_fires": 0}}
    new = {"alarms_raised": 2, "detection": {"final_error_m": 1.9, "missed_fires": 1}}
    rows = {
        r["metric"]: r
        for r in compare(
            golden,
            new,
            {
                "alarms_raised": 0,
                "detection.final_error_m": 1.0,
                "detection.missed_fires": 0,
                "grid.auroc": 0.1,
            },
        )
    }
    assert rows["alarms_raised"]["ok"] and rows["detection.final_error_m"]["ok"]
    assert not rows["detection.missed_fires"]["ok"]
    assert "grid.auroc" not in rows  # absent from both: not compared
    one_sided = compare({"grid": {"auroc": 0.9}}, {"grid": {"auroc": None}}, {"grid.auroc": 0.1})
    assert one_sided[0]["ok"] is False  # a metric that vanished is a regression


def test_every_bundled_scenario_has_golden_metrics_that_meet_its_bounds():
    """Quick and full goldens exist, and the runs they record met the scenario's bounds."""
    import json

    for name in bundled():
        assert find_scenario(name) == bundled()[name]
        for full in (False, True):
            path = golden_path(name, full=full)
            flag = " --full" if full else ""
            assert path.is_file(), f"run: firebench regress{flag} --update {name}"
            golden = json.loads(path.read_text())
            assert golden["scenario"] == name
            assert golden["expectations"]["met"], (path.name, golden["expectations"]["failures"])
