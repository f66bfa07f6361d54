"""Calibration statistics and the calibration file."""

import json

import numpy as np
import pytest

from sensors.calibration import (
    Calibration,
    OutcomeTally,
    fit_range_taper,
    load_calibration,
    range_taper,
    save_calibration,
    wilson_interval,
)
from sensors.errors import SensorError


def test_wilson_interval_known_values_and_coverage():
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(50, 100)
    assert (lo, hi) == pytest.approx((0.4038, 0.5962), abs=1e-4)
    # coverage: a 95 % interval holds the true p in ~95 % of experiments
    rng = np.random.default_rng(0)
    p, n, trials = 0.1, 200, 4000
    k = rng.binomial(n, p, trials)
    cover = np.mean([lo <= p <= hi for lo, hi in (wilson_interval(int(x), n) for x in k)])
    # binomial std of the coverage estimate ~0.0035: 0.95 +- 4 std
    assert 0.936 <= cover <= 0.964


def test_taper_fit_recovers_known_parameters():
    d = np.arange(5.0, 100.0, 10.0)
    truth = 0.05 + range_taper(d, 80.0, 2.0) * (0.95 - 0.05)
    fit = fit_range_taper(d, truth, np.full(d.size, 100), p_edge=0.05, p_d_near=0.95)
    assert fit["range_m"] == pytest.approx(80.0, rel=0.03)
    assert fit["exponent_k"] == pytest.approx(2.0, rel=0.1)
    assert fit["rms"] < 0.01


def _tally(seed=0, n=400):
    rng = np.random.default_rng(seed)
    t = OutcomeTally()
    for _ in range(n):
        r = rng.uniform(5, 150)
        fire = rng.random() < 0.5
        p = (0.95 if r < 60 else 0.3) if fire else 0.05
        t.add_frame(fire, rng.random() < p, r)
    seg = np.zeros((10, 10), bool)
    truth = np.zeros((10, 10), bool)
    truth[2:5, 2:5] = True
    seg[3:6, 3:6] = True
    t.add_pixels(seg, truth)
    return t


def test_tally_rates_intervals_and_pixels():
    cal = _tally().calibration()
    assert cal.n == cal.n_fire + cal.n_clear == 400
    assert cal.p_d_ci[0] <= cal.p_d <= cal.p_d_ci[1]
    assert cal.p_f == pytest.approx(0.05, abs=0.04)
    assert cal.pixel["p_d"] == pytest.approx(4 / 9)
    assert cal.pixel["p_f"] == pytest.approx(5 / 91)
    assert "taper" in cal.range and 40 < cal.range["taper"]["range_m"] < 200
    with pytest.raises(SensorError, match="segmentation"):
        OutcomeTally().add_pixels(np.zeros((2, 2), bool), np.zeros((3, 3), bool))


def test_file_round_trip_and_errors(tmp_path):
    c = _tally().calibration()
    cal = Calibration(c, c, c, {"views": 400})
    path = tmp_path / "calibration.json"
    save_calibration(cal, path)
    doc = json.loads(path.read_text())
    for name in ("uv", "ir", "visual"):
        assert {"p_d", "p_f", "p_d_ci", "p_f_ci", "n", "pixel"} <= set(doc[name])
    back = load_calibration(path)
    assert back.ir.p_d == pytest.approx(c.p_d) and back.meta == {"views": 400}
    bad = dict(doc)
    del bad["visual"]
    (tmp_path / "a.json").write_text(json.dumps(bad))
    with pytest.raises(SensorError, match=r"a\.json: missing sensor 'visual'"):
        load_calibration(tmp_path / "a.json")
    bad = json.loads(path.read_text())
    bad["uv"]["p_f"] = 1.5
    (tmp_path / "b.json").write_text(json.dumps(bad))
    with pytest.raises(SensorError, match=r"b\.json: uv\.p_f must lie in \[0, 1\]"):
        load_calibration(tmp_path / "b.json")
    bad = json.loads(path.read_text())
    bad["lidar"] = {}
    (tmp_path / "c.json").write_text(json.dumps(bad))
    with pytest.raises(SensorError, match="unknown keys"):
        load_calibration(tmp_path / "c.json")
    with pytest.raises(SensorError, match="not found"):
        load_calibration(tmp_path / "none.json")
    (tmp_path / "d.json").write_text("{")
    with pytest.raises(SensorError, match="not valid JSON: line 1"):
        load_calibration(tmp_path / "d.json")


def test_empty_class_and_loose_files_are_refused(tmp_path):
    t = OutcomeTally()
    t.add_frame(True, True, 10.0)
    with pytest.raises(SensorError, match=r"ir: 1 frames with fire and 0 without"):
        t.calibration(name="ir")
    c = _tally().calibration()
    path = tmp_path / "calibration.json"
    save_calibration(Calibration(c, c, c), path)
    for mutate, message in (
        (lambda d: d["uv"].update(n=True), r"uv\.n must be a positive integer"),
        (lambda d: d["ir"].update(pixel="x"), r"ir\.pixel must be an object"),
        (lambda d: d["visual"]["pixel"].update(p_f=2.0), r"visual\.pixel\.p_f must lie"),
    ):
        doc = json.loads(path.read_text())
        mutate(doc)
        bad = tmp_path / "bad.json"
        bad.write_text(json.dumps(doc))
        with pytest.raises(SensorError, match=message):
            load_calibration(bad)


def _saved(tmp_path):
    c = _tally().calibration()
    path = tmp_path / "calibration.json"
    save_calibration(Calibration(c, c, c, {"ir_threshold_counts": 4786}), path)
    return path


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.update(meta=5), r"meta must be an object, got 5"),
        (lambda d: d["ir"].update(n_fire="many"), r"ir\.n_fire must be an integer >= 0"),
        (lambda d: d["ir"].update(n_clear=-3), r"ir\.n_clear must be an integer >= 0"),
        (lambda d: d["meta"].update(ir_threshold_counts="high"), r"ir_threshold_counts must be"),
        (lambda d: d["meta"].update(ir_threshold_counts=-5), r"ir_threshold_counts must be"),
        (lambda d: d["meta"].update(ir_threshold_counts=10**6), r"\[0, 16383\]"),
        (lambda d: d["uv"].update(p_d=True), r"uv\.p_d must be a number in \[0, 1\], got True"),
        (
            lambda d: d["uv"].update(p_f="0.05"),
            r"uv\.p_f must be a number in \[0, 1\], got '0\.05'",
        ),
        (lambda d: d["ir"].update(range=7), r"ir\.range must be an object"),
        (
            lambda d: d["ir"].update(pixel={"p_d": 0.5, "n_fire_px": -3}),
            r"ir\.pixel\.n_fire_px must be an integer >= 0",
        ),
    ],
)
def test_hostile_calibration_values_are_named(tmp_path, mutate, message):
    doc = json.loads(_saved(tmp_path).read_text())
    mutate(doc)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(SensorError, match=message):
        load_calibration(bad)


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        ('{"uv": 1}'.encode("utf-16"), "not UTF-8"),
        ('{"meta": {"note": "é"}}'.encode("latin-1"), "not UTF-8 text"),
        (b'{"a": 1, "a": 2}', "appears twice"),
        (b"[" * 100_000 + b"]" * 100_000, "cannot read"),
        (b'{"n": ' + b"9" * 5000 + b"}", "not a readable JSON"),
    ],
)
def test_calibration_bytes_that_are_not_a_json_document_are_named(tmp_path, raw, message):
    bad = tmp_path / "bad.json"
    bad.write_bytes(raw)
    with pytest.raises(SensorError, match=message) as exc:
        load_calibration(bad)
    assert len(str(exc.value)) < 300


def test_the_counts_bound_is_the_ir_cameras():
    from sensors.calibration import IR_COUNTS_MAX
    from sensors.infrared import _COUNTS_MAX

    assert IR_COUNTS_MAX == _COUNTS_MAX
