"""Sensor-model calibration: measured detection rates with confidence, and ``calibration.json``.

The paper's Table 1 gives, per sensor, a detection probability ``P_D`` and a false-positive
probability ``P_F`` "measured with a large set of images": per reading or per frame, a reading
or frame with fire in view is *detected* when the chain says fire, and one without fire in view
raises a *false detection* when it says fire. :class:`OutcomeTally` counts exactly that, at
frame level and at pixel level (a segmented pixel against the ground-truth fire mask), binned
by range, and turns the counts into :class:`SensorCalibration` with Wilson 95 % intervals.

Range dependence: the fuser's weighting functions (eqs. 8-9) shrink ``P_D`` and ``P_F`` towards
a common ``P_edge`` as ``c(d) = 1 - (d / range)^(2k)`` falls to 0; :func:`fit_range_taper`
fits ``range`` and ``k`` to the measured ``P_D(d)`` by weighted least squares.

The UV detector's operating curve (``P_D`` and ``P_F`` against the count threshold, the paper's
fire-sensor curve) is stored with it.

File format (``calibration.json``): keys ``uv``, ``ir``, ``visual``, each with the frame-level
``p_d``, ``p_f``, their 95 % intervals ``p_d_ci``, ``p_f_ci``, the number of frames ``n``
(``n_fire`` + ``n_clear``), ``pixel`` (the pixel-level figures, or null for the UV sensor),
``range`` (the per-bin rates and the fitted taper) and, for ``uv``, ``operating_curve``; plus
``meta`` (how it was measured). :func:`load_calibration` refuses a file that does not match
this layout, naming the file and the key.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from sensors.errors import SensorError

SENSORS = ("uv", "ir", "visual")
_Z95 = 1.959963984540054  # two-sided 95 % normal quantile


def wilson_interval(k: int, n: int, z: float = _Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k / n`` (95 % by default).

    Chosen over the normal interval because Table 1's rates sit near 0 and 1 (P_D = 100 %),
    where the normal interval collapses to a point.
    """
    if n <= 0:
        return (0.0, 1.0)
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo = 0.0 if k <= 0 else max(0.0, centre - half)  # exact ends, not rounding residues
    hi = 1.0 if k >= n else min(1.0, centre + half)
    return (lo, hi)


def range_taper(distance_m: np.ndarray, range_m: float, exponent_k: float) -> np.ndarray:
    """The fuser's confidence taper ``c(d) = 1 - (d / range)^(2k)`` clipped to [0, 1]."""
    d = np.asarray(distance_m, dtype=np.float64)
    return np.clip(1.0 - (d / range_m) ** (2.0 * exponent_k), 0.0, 1.0)


def fit_range_taper(
    distance_m: np.ndarray,
    p_d: np.ndarray,
    n: np.ndarray,
    p_edge: float,
    p_d_near: float | None = None,
) -> dict[str, float]:
    """Fit ``range`` and ``k`` of ``P_D(d) = P_edge + c(d) (P_D - P_edge)`` (eqs. 8-9).

    Weighted least squares (weights: frames per bin) on a grid of ``range`` (from the nearest
    bin to twice the farthest) and ``k`` (0.5 .. 8), ``P_D`` near the sensor taken from the
    nearest bins unless given.

    Args:
        distance_m: (B,) bin centres, metres.
        p_d: (B,) measured detection rates.
        n: (B,) frames per bin.
        p_edge: the value the taper falls to.
        p_d_near: short-range ``P_D`` (None: the weighted mean of the nearest third of bins).

    Returns:
        ``{"range_m", "exponent_k", "p_d_near", "rms"}``.
    """
    d = np.asarray(distance_m, dtype=np.float64)
    p = np.asarray(p_d, dtype=np.float64)
    w = np.asarray(n, dtype=np.float64)
    keep = w > 0
    d, p, w = d[keep], p[keep], w[keep]
    if d.size < 2:
        raise SensorError("fit_range_taper: need at least two populated range bins")
    if p_d_near is None:
        near = np.argsort(d)[: max(1, d.size // 3)]
        p_d_near = float(np.average(p[near], weights=w[near]))
    best = (math.inf, float(d.max()), 1.0)
    for r in np.linspace(float(d.min()), 2.0 * float(d.max()), 160):
        for k in np.linspace(0.5, 8.0, 31):
            model = p_edge + range_taper(d, r, k) * (p_d_near - p_edge)
            err = float(np.average((model - p) ** 2, weights=w))
            if err < best[0]:
                best = (err, float(r), float(k))
    return {
        "range_m": round(best[1], 2),
        "exponent_k": round(best[2], 3),
        "p_d_near": round(p_d_near, 4),
        "rms": round(math.sqrt(best[0]), 4),
    }


@dataclass
class OutcomeTally:
    """Counts of one sensor's outcomes over many frames or readings.

    Attributes:
        range_bins_m: bin edges for the range dependence, metres.
    """

    range_bins_m: tuple[float, ...] = (0.0, 20.0, 40.0, 60.0, 80.0, 100.0, 140.0, 200.0)
    fire_frames: int = 0
    fire_detected: int = 0
    clear_frames: int = 0
    clear_false: int = 0
    pixel_fire: int = 0
    pixel_tp: int = 0
    pixel_clear: int = 0
    pixel_fp: int = 0
    _bins: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        nb = len(self.range_bins_m) - 1
        for key in ("fire_n", "fire_k", "clear_n", "clear_k"):
            self._bins[key] = np.zeros(nb, np.int64)

    def _bin(self, range_m: float) -> int:
        edges = np.asarray(self.range_bins_m)
        return int(np.clip(np.searchsorted(edges, range_m, side="right") - 1, 0, len(edges) - 2))

    def add_frame(self, fire_in_view: bool, detected: bool, range_m: float) -> None:
        """One frame or reading: was fire in view, did the chain say fire, at what range."""
        b = self._bin(range_m)
        if fire_in_view:
            self.fire_frames += 1
            self.fire_detected += int(detected)
            self._bins["fire_n"][b] += 1
            self._bins["fire_k"][b] += int(detected)
        else:
            self.clear_frames += 1
            self.clear_false += int(detected)
            self._bins["clear_n"][b] += 1
            self._bins["clear_k"][b] += int(detected)

    def add_pixels(self, segmented: np.ndarray, truth: np.ndarray) -> None:
        """Pixel-level counts of a binary segmentation against the ground-truth fire mask."""
        s = np.asarray(segmented, dtype=bool)
        t = np.asarray(truth, dtype=bool)
        if s.shape != t.shape:
            raise SensorError(f"add_pixels: segmentation {s.shape} vs truth {t.shape}")
        self.pixel_fire += int(t.sum())
        self.pixel_tp += int((s & t).sum())
        self.pixel_clear += int((~t).sum())
        self.pixel_fp += int((s & ~t).sum())

    def calibration(self, p_edge: float | None = None, name: str = "sensor") -> SensorCalibration:
        """The measured rates with their 95 % intervals (and the range taper when it fits).

        Raises:
            SensorError: no frame with fire, or none without (a rate would be undefined).
        """
        if not self.fire_frames or not self.clear_frames:
            raise SensorError(
                f"{name}: {self.fire_frames} frames with fire and {self.clear_frames} without; "
                "both are needed to measure P_D and P_F (enlarge the reference set)"
            )
        p_d = self.fire_detected / self.fire_frames if self.fire_frames else float("nan")
        p_f = self.clear_false / self.clear_frames if self.clear_frames else float("nan")
        edges = np.asarray(self.range_bins_m)
        centres = 0.5 * (edges[:-1] + edges[1:])
        fn, fk = self._bins["fire_n"], self._bins["fire_k"]
        cn, ck = self._bins["clear_n"], self._bins["clear_k"]
        rng_info: dict[str, object] = {
            "bins_m": [float(e) for e in edges],
            "fire_frames": fn.tolist(),
            "p_d": [float(k / n) if n else None for k, n in zip(fk, fn, strict=True)],
            "clear_frames": cn.tolist(),
            "p_f": [float(k / n) if n else None for k, n in zip(ck, cn, strict=True)],
        }
        edge = p_f if p_edge is None else p_edge
        if np.count_nonzero(fn) >= 2 and math.isfinite(edge):
            with np.errstate(invalid="ignore", divide="ignore"):
                rates = np.where(fn > 0, fk / np.maximum(fn, 1), 0.0)
            rng_info["taper"] = fit_range_taper(centres, rates, fn, edge)
        pixel = None
        if self.pixel_fire or self.pixel_clear:
            pixel = {
                "p_d": self.pixel_tp / self.pixel_fire if self.pixel_fire else None,
                "p_f": self.pixel_fp / self.pixel_clear if self.pixel_clear else None,
                "p_d_ci": list(wilson_interval(self.pixel_tp, self.pixel_fire)),
                "p_f_ci": list(wilson_interval(self.pixel_fp, self.pixel_clear)),
                "n_fire_px": self.pixel_fire,
                "n_clear_px": self.pixel_clear,
            }
        return SensorCalibration(
            p_d=p_d,
            p_f=p_f,
            p_d_ci=wilson_interval(self.fire_detected, self.fire_frames),
            p_f_ci=wilson_interval(self.clear_false, self.clear_frames),
            n=self.fire_frames + self.clear_frames,
            n_fire=self.fire_frames,
            n_clear=self.clear_frames,
            pixel=pixel,
            range=rng_info,
        )


@dataclass(frozen=True)
class SensorCalibration:
    """Measured figures of one sensor chain (see the module docstring for the keys)."""

    p_d: float
    p_f: float
    p_d_ci: tuple[float, float]
    p_f_ci: tuple[float, float]
    n: int
    n_fire: int
    n_clear: int
    pixel: dict | None = None
    range: dict | None = None
    operating_curve: list | None = None


@dataclass(frozen=True)
class Calibration:
    """All three sensors' calibrations and how they were measured."""

    uv: SensorCalibration
    ir: SensorCalibration
    visual: SensorCalibration
    meta: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        """The ``calibration.json`` document."""
        return {name: asdict(getattr(self, name)) for name in SENSORS} | {"meta": self.meta}


def save_calibration(calibration: Calibration, path: str | Path) -> None:
    """Write ``calibration.json`` atomically (a temporary file renamed over the target)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(calibration.to_json(), indent=2, allow_nan=False))
    os.replace(tmp, path)


_REQUIRED = ("p_d", "p_f", "p_d_ci", "p_f_ci", "n", "pixel")


def _short(value: object) -> str:
    """A value for a message, cut to 60 characters."""
    if isinstance(value, dict | list):
        return f"<{type(value).__name__} of {len(value)} items>"
    text = repr(value).encode("ascii", "backslashreplace").decode("ascii")
    return text if len(text) <= 60 else text[:57] + "..."


def _probability(path: Path, key: str, value: object) -> float:
    """A JSON number in [0, 1]: ``true`` and ``"0.05"`` are not probabilities."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SensorError(f"{path}: {key} must be a number in [0, 1], got {_short(value)}")
    v = float(value)
    if not (0.0 <= v <= 1.0):
        raise SensorError(f"{path}: {key} must lie in [0, 1], got {v!r}")
    return v


def _count(path: Path, key: str, value: object, *, positive: bool = False) -> int:
    """A JSON integer >= 0 (> 0 when ``positive``)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < int(positive):
        need = "a positive integer" if positive else "an integer >= 0"
        raise SensorError(f"{path}: {key} must be {need}, got {_short(value)}")
    return value


IR_COUNTS_MAX = 2**14 - 1
"""The IR camera's largest count (its 14-bit output, ``sensors.infrared``); kept here so that
reading a calibration needs no camera model (and no OpenGL)."""

MAX_CALIBRATION_BYTES = 16 << 20
"""Largest calibration.json read (the bundled ones are a few kB)."""


def load_calibration(path: str | Path) -> Calibration:
    """Read and validate ``calibration.json``; errors name the file and the key."""
    path = Path(path)
    try:
        if path.stat().st_size > MAX_CALIBRATION_BYTES:
            raise SensorError(f"{path}: more than {MAX_CALIBRATION_BYTES} bytes")
        doc = json.loads(path.read_bytes().decode("utf-8"), object_pairs_hook=_unique_keys(path))
    except FileNotFoundError:
        raise SensorError(f"{path}: calibration file not found") from None
    except UnicodeDecodeError as exc:
        raise SensorError(
            f"{path}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset "
            f"{exc.start}); JSON files are UTF-8"
        ) from None
    except (OSError, RecursionError) as exc:
        raise SensorError(f"{path}: cannot read ({type(exc).__name__})") from None
    except json.JSONDecodeError as exc:
        raise SensorError(
            f"{path}: not valid JSON: line {exc.lineno}, column {exc.colno}: {exc.msg}"
        ) from None
    except SensorError:
        raise
    except ValueError as exc:  # an integer too long to parse
        raise SensorError(f"{path}: not a readable JSON calibration ({_short(str(exc))})") from None
    if not isinstance(doc, dict):
        raise SensorError(f"{path}: top level must be an object with keys {SENSORS}")
    out = {}
    for name in SENSORS:
        if name not in doc or not isinstance(doc[name], dict):
            raise SensorError(f"{path}: missing sensor {name!r} (need {', '.join(SENSORS)})")
        entry = doc[name]
        for key in _REQUIRED:
            if key not in entry:
                raise SensorError(f"{path}: {name}.{key} is missing")
        p_d = _probability(path, f"{name}.p_d", entry["p_d"])
        p_f = _probability(path, f"{name}.p_f", entry["p_f"])
        cis = []
        for key in ("p_d_ci", "p_f_ci"):
            ci = entry[key]
            if not (isinstance(ci, list | tuple) and len(ci) == 2):
                raise SensorError(f"{path}: {name}.{key} must be [low, high]")
            lo = _probability(path, f"{name}.{key}[0]", ci[0])
            hi = _probability(path, f"{name}.{key}[1]", ci[1])
            if lo > hi:
                raise SensorError(f"{path}: {name}.{key} has low > high")
            cis.append((lo, hi))
        n = _count(path, f"{name}.n", entry["n"], positive=True)
        n_fire = _count(path, f"{name}.n_fire", entry.get("n_fire", 0))
        n_clear = _count(path, f"{name}.n_clear", entry.get("n_clear", 0))
        for key in ("range", "operating_curve"):
            if entry.get(key) is not None and not isinstance(entry[key], dict | list):
                raise SensorError(
                    f"{path}: {name}.{key} must be an object, a list or null, got "
                    f"{_short(entry[key])}"
                )
        pixel = entry["pixel"]
        if pixel is not None:
            if not isinstance(pixel, dict):
                raise SensorError(f"{path}: {name}.pixel must be an object or null")
            for key in ("p_d", "p_f"):
                if pixel.get(key) is not None:
                    _probability(path, f"{name}.pixel.{key}", pixel[key])
            for key in ("n_fire_px", "n_clear_px"):
                if pixel.get(key) is not None:
                    _count(path, f"{name}.pixel.{key}", pixel[key])
        out[name] = SensorCalibration(
            p_d=p_d,
            p_f=p_f,
            p_d_ci=cis[0],
            p_f_ci=cis[1],
            n=n,
            n_fire=n_fire,
            n_clear=n_clear,
            pixel=entry["pixel"],
            range=entry.get("range"),
            operating_curve=entry.get("operating_curve"),
        )
    unknown = set(doc) - set(SENSORS) - {"meta"}
    if unknown:
        shown = ", ".join(_short(k) for k in sorted(unknown)[:5])
        raise SensorError(f"{path}: unknown keys {shown} (sensors are {SENSORS})")
    meta = doc.get("meta", {})
    if not isinstance(meta, dict):
        raise SensorError(f"{path}: meta must be an object, got {_short(meta)}")
    thr = meta.get("ir_threshold_counts")
    if thr is not None:
        if isinstance(thr, bool) or not isinstance(thr, int) or not 0 <= thr <= IR_COUNTS_MAX:
            raise SensorError(
                f"{path}: meta.ir_threshold_counts must be null or an integer in "
                f"[0, {IR_COUNTS_MAX}] (the IR camera's counts), got {_short(thr)}"
            )
    return Calibration(out["uv"], out["ir"], out["visual"], meta)


def _unique_keys(path: Path):
    """A JSON ``object_pairs_hook`` that refuses a key given twice (JSON keeps the last)."""

    def hook(pairs: list[tuple[str, object]]) -> dict:
        out: dict = {}
        for k, v in pairs:
            if k in out:
                raise SensorError(f"{path}: key {_short(k)} appears twice in one object")
            out[k] = v
        return out

    return hook
