"""The fuser's sensor models: Table 1 by default, or measured ones from ``calibration.json``.

The paper's fuser uses Table 1 (UV 95/5, IR 100/10, visual 90/3 per cent), and so does this
bench unless a calibration is given (:func:`fusion_models`). What each measured figure feeds:

* UV fire sensor: the likelihood of eqs. (7)-(13) is per *reading*, so it takes the frame-level
  ``p_d`` / ``p_f``; the fitted range taper sets ``max_range_m`` and ``taper_exponent``.
* IR and visual cameras: eq. (15) is a likelihood per *pixel*, so they take the pixel-level
  ``p_d`` / ``p_f`` (falling back to the frame-level rates if a file has no pixel figures);
  the fitted taper sets ``range_m`` and ``taper_exponent``.

A measured rate is a count, ``k`` of ``n``: the fuser takes its posterior mean under a uniform
prior, ``(k + 1) / (n + 2)`` (Laplace's rule of succession), which is never 0 or 1, and clips
``P_D(d)``, ``P_F(d)`` at ``epsilon = 1 / (n + 2)`` with the larger of the two counts, so the
clip never moves a measured rate. A calibration that found no IR miss in 80 000 fire pixels
thus says "misses at most about one in 80 000", where Table 1's "100 %" (whole per cent) says
"at most 0.5 %" (the fuser's default ``epsilon``, :mod:`fusion.camera`).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from fusion.camera import IR_CAMERA, VISUAL_CAMERA, CameraSensorModel
from fusion.fire_sensor import FireSensorModel
from sensors.calibration import Calibration, SensorCalibration, load_calibration

#: Table 1 of the paper, frame level, as the fuser uses it by default.
TABLE_1 = {
    "uv": {"p_d": 0.95, "p_f": 0.05},
    "ir": {"p_d": 1.00, "p_f": 0.10},
    "visual": {"p_d": 0.90, "p_f": 0.03},
}


def _taper(cal: SensorCalibration) -> dict | None:
    return (cal.range or {}).get("taper")


def succession(rate: float, n: int) -> float:
    """Posterior mean ``(k + 1) / (n + 2)`` of a rate measured as ``k = rate * n`` of ``n``."""
    return (float(rate) * n + 1.0) / (n + 2.0)


def _rates(p_d: float, p_f: float, n_fire: int, n_clear: int) -> dict[str, float]:
    """``p_d``, ``p_f`` by the rule of succession and the clip that never moves them."""
    return {
        "p_d": succession(p_d, n_fire),
        "p_f": succession(p_f, n_clear),
        "epsilon": 1.0 / (max(n_fire, n_clear) + 2.0),
    }


def _camera(default: CameraSensorModel, cal: SensorCalibration) -> CameraSensorModel:
    pixel = cal.pixel or {}
    if pixel.get("p_d") is not None and pixel.get("n_fire_px") is not None:
        rates = _rates(pixel["p_d"], pixel["p_f"], pixel["n_fire_px"], pixel["n_clear_px"])
    elif pixel.get("p_d") is not None:  # pixel rates without their counts: as given
        rates = {"p_d": float(pixel["p_d"]), "p_f": float(pixel["p_f"])}
    else:
        rates = _rates(cal.p_d, cal.p_f, cal.n_fire, cal.n_clear)
    model = replace(default, **rates)
    taper = _taper(cal)
    if taper:
        model = replace(model, range_m=taper["range_m"], taper_exponent=taper["exponent_k"])
    return model


def fusion_models(
    calibration: Calibration | str | Path | None = None,
) -> dict[str, FireSensorModel | CameraSensorModel]:
    """``{"uv": FireSensorModel, "ir": CameraSensorModel, "visual": CameraSensorModel}``.

    Args:
        calibration: None for Table 1, a :class:`sensors.calibration.Calibration`, or the path
            of a ``calibration.json`` (validated; errors name the file and key).
    """
    if calibration is None:
        return {"uv": FireSensorModel(), "ir": IR_CAMERA, "visual": VISUAL_CAMERA}
    if not isinstance(calibration, Calibration):
        calibration = load_calibration(calibration)
    cal = calibration.uv
    uv = replace(FireSensorModel(), **_rates(cal.p_d, cal.p_f, cal.n_fire, cal.n_clear))
    taper = _taper(calibration.uv)
    if taper:
        uv = replace(uv, max_range_m=taper["range_m"], taper_exponent=taper["exponent_k"])
    return {
        "uv": uv,
        "ir": _camera(IR_CAMERA, calibration.ir),
        "visual": _camera(VISUAL_CAMERA, calibration.visual),
    }
