"""The frames' evidence correlation (``firebench correlation``): estimator and recorder."""

import dataclasses
import json

import numpy as np
import pytest

from scenarios.cli import main
from scenarios.correlation import (
    EvidenceRecorder,
    autocorrelation,
    integrated_autocorrelation_time,
    measure_correlation,
)
from scenarios.runner import prepare
from scenarios.spec import ScenarioError


def ar1(r: float, n_series: int, n: int, seed: int) -> list[np.ndarray]:
    """First-order autoregressive series, stationary from their first sample."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_series):
        e = rng.standard_normal(n)
        x = np.empty(n)
        x[0] = e[0] / np.sqrt(1.0 - r * r)
        for i in range(1, n):
            x[i] = r * x[i - 1] + e[i]
        out.append(x + 3.0)  # a mean, which each series' centring removes
    return out


@pytest.mark.parametrize("r", [0.0, 0.5, 0.8])
def test_tau_int_of_an_ar1_series_is_one_plus_r_over_one_minus_r(r):
    """Analytic: tau_int = (1 + r) / (1 - r); 100 000 samples give it within ~4 % (1 sigma,
    Madras-Sokal variance 2 (2M + 1) / N tau^2), so 15 % is a > 3 sigma bound."""
    series = ar1(r, 50, 2_000, seed=int(r * 10))
    tau, window = integrated_autocorrelation_time(series)
    expected = (1.0 + r) / (1.0 - r)
    assert tau == pytest.approx(expected, rel=0.15)
    assert window >= 5.0 * tau  # Sokal's window
    rho = autocorrelation(series, 3)
    np.testing.assert_allclose(rho, [1.0, r, r**2, r**3], atol=0.02)


def test_pooled_series_are_centred_each_on_its_own_mean():
    """Two white-noise series far apart in mean are not one correlated series."""
    rng = np.random.default_rng(3)
    series = [rng.standard_normal(3_000), rng.standard_normal(3_000) + 50.0]
    tau, _ = integrated_autocorrelation_time(series)
    assert tau == pytest.approx(1.0, abs=0.15)


def test_too_short_or_constant_series_are_refused():
    with pytest.raises(ScenarioError, match="too short"):
        integrated_autocorrelation_time([np.arange(30.0)])  # a ramp: all correlation
    with pytest.raises(ScenarioError, match="no variance"):
        integrated_autocorrelation_time([np.ones(100)])
    with pytest.raises(ScenarioError, match="finite"):
        autocorrelation([np.array([1.0, np.nan, 2.0])], 1)


def test_recorder_splits_series_at_gaps_and_drops_short_ones():
    rec = EvidenceRecorder(None, {})
    times = [0.0, 0.2, 0.4, 0.6, 1.6, 1.8, 2.0]  # a gap after 0.6 s
    rec.samples[("visual", 1, "a")] = [(t, float(i)) for i, t in enumerate(times)]
    rec.samples[("visual", 2, "a")] = [(5.0, 1.0), (5.2, 2.0)]
    rec.samples[("ir", 1, "a")] = [(0.0, 1.0), (1.0, 2.0), (2.0, 3.0)]
    got = rec.series("visual", 0.2, min_frames=3)
    assert [x.tolist() for x in got] == [[0.0, 1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]
    assert [x.tolist() for x in rec.series("ir", 1.0, min_frames=3)] == [[1.0, 2.0, 3.0]]


def test_cli_writes_correlation_json(tmp_path, capsys):
    """End to end on paper_field_test (quick, one seed): its IR frames' correlation."""
    out = tmp_path / "corr"
    rc = main(
        ["correlation", "paper_field_test", "--quick", "--seeds", "0", "--min-frames", "10",
         "--out", str(out)]
    )  # fmt: skip
    assert rc == 0
    data = json.loads((out / "correlation.json").read_text())
    assert data["scenario"] == "paper_field_test" and data["seeds"] == [0] and data["quick"]
    ir = data["cameras"]["ir"]
    assert ir["series"] >= 1 and ir["frames"] >= 10
    assert ir["tau_int_s"] == pytest.approx(ir["tau_int_frames"] * ir["frame_interval_s"], 1e-3)
    assert ir["evidence_weight"] == pytest.approx(min(1.0, 1.0 / ir["tau_int_frames"]), 1e-3)
    assert "tau_int" in capsys.readouterr().out


def test_a_scenario_without_a_camera_is_refused_before_flying():
    s = prepare("paper_field_test", quick=True)
    no_confirmer = dataclasses.replace(s, fleet=(s.vehicle("searcher"),))
    with pytest.raises(ScenarioError, match="no confirmer with a camera"):
        measure_correlation(no_confirmer, [0])
    with pytest.raises(ScenarioError, match="min-frames"):
        measure_correlation(s, [0], min_frames=1)


def test_a_camera_whose_series_are_too_short_is_reported_the_others_measured(monkeypatch):
    """One camera's unmeasurable series (a ramp) do not cost the other camera its figure."""
    import types

    import scenarios.mission as mission

    s = prepare("tower_watch", quick=True)
    world = types.SimpleNamespace(config=types.SimpleNamespace(fires=()))
    geometry = types.SimpleNamespace(origin_m=(0.0, 0.0), resolution_m=1.0, shape=(10, 10))
    monkeypatch.setattr(mission, "build_scenario_world", lambda run: world)
    monkeypatch.setattr(mission, "grid_geometry", lambda run, w: geometry)
    monkeypatch.setattr(mission, "run_mission", lambda run, **kw: None)
    noise = np.random.default_rng(4).standard_normal(2_000)

    def series(self, camera, interval_s, min_frames):
        return [np.arange(30.0)] if camera == "ir" else [noise]

    monkeypatch.setattr(EvidenceRecorder, "series", series)
    out = measure_correlation(s, [0], min_frames=20)
    assert "too short" in out["cameras"]["ir"]["unmeasured"]
    assert "tau_int_s" not in out["cameras"]["ir"]
    assert out["cameras"]["visual"]["tau_int_frames"] == pytest.approx(1.0, abs=0.15)
