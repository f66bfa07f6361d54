"""Table 1 by default; a measured calibration when given."""

import numpy as np
import pytest

from scenarios.sensor_models import TABLE_1, fusion_models
from sensors.calibration import Calibration, SensorCalibration, save_calibration


def test_default_is_table_1():
    models = fusion_models()
    for name, rates in TABLE_1.items():
        assert models[name].p_d == rates["p_d"] and models[name].p_f == rates["p_f"]


def test_measured_calibration_feeds_the_fuser(tmp_path):
    taper = {"taper": {"range_m": 55.0, "exponent_k": 1.5, "p_d_near": 0.9, "rms": 0.01}}
    uv = SensorCalibration(0.93, 0.06, (0.9, 0.95), (0.04, 0.08), 500, 250, 250, None, taper)
    cam = SensorCalibration(
        0.97, 0.09, (0.9, 1.0), (0.07, 0.11), 300, 150, 150, {"p_d": 0.8, "p_f": 0.002}, taper
    )
    path = tmp_path / "calibration.json"
    save_calibration(Calibration(uv, cam, cam), path)
    models = fusion_models(path)
    # rule of succession: (k + 1) / (n + 2) with k = rate * n; the clip 1 / (n + 2)
    uv_m = models["uv"]
    assert (uv_m.p_d, uv_m.p_f) == pytest.approx((233.5 / 252, 16.0 / 252))
    assert uv_m.epsilon == pytest.approx(1 / 252) and uv_m.max_range_m == 55.0
    # cameras: the likelihood is per pixel, so the pixel-level rates (here without counts)
    assert (models["ir"].p_d, models["ir"].p_f) == pytest.approx((0.8, 0.002))
    assert models["visual"].taper_exponent == 1.5


def test_perfect_measured_rate_becomes_its_sample_size(tmp_path):
    """No miss in n pixels: P_D = (n + 1) / (n + 2), never 1, and the clip leaves it there."""
    frame = SensorCalibration(0.95, 0.05, (0.9, 1.0), (0.0, 0.1), 200, 100, 100, None, None)
    pixel = {"p_d": 1.0, "p_f": 0.0, "n_fire_px": 998, "n_clear_px": 4998}
    cam = SensorCalibration(1.0, 0.1, (0.98, 1.0), (0.07, 0.11), 300, 150, 150, pixel, None)
    path = tmp_path / "calibration.json"
    save_calibration(Calibration(frame, cam, cam), path)
    ir = fusion_models(path)["ir"]
    assert ir.p_d == pytest.approx(999 / 1000) and ir.p_f == pytest.approx(1 / 5000)
    p_d, p_f = ir.detection_probabilities(np.array([10.0]))
    assert float(p_d[0]) == pytest.approx(999 / 1000, rel=1e-6)  # not clipped
    assert float(p_f[0]) == pytest.approx(1 / 5000, rel=1e-5)


def test_a_file_without_counts_keeps_its_rates(tmp_path):
    uv = SensorCalibration(0.93, 0.06, (0.9, 0.95), (0.04, 0.08), 500, 0, 0, None, None)
    cam = SensorCalibration(0.97, 0.09, (0.9, 1.0), (0.07, 0.11), 300, 0, 0, {"p_d": 0.8}, None)
    path = tmp_path / "calibration.json"
    save_calibration(Calibration(uv, cam, cam), path)
    models = fusion_models(path)
    assert (models["uv"].p_d, models["uv"].p_f, models["uv"].epsilon) == (0.93, 0.06, 0.005)
    # pixel p_d with no count, no pixel p_f: the frame-level p_f
    assert (models["ir"].p_d, models["ir"].p_f) == (0.8, 0.09)
