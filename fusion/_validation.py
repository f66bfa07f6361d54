"""Boundary checks shared by the fusion modules (private)."""

from __future__ import annotations

import numpy as np

from fusion.errors import FusionInputError


def finite_array(name: str, value: object, shape: tuple[int | None, ...]) -> np.ndarray:
    """Return ``value`` as a float64 array of ``shape`` (None = any), all finite.

    Raises:
        FusionInputError: naming ``name`` when the shape is wrong or a value is not finite.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FusionInputError(f"{name}: not a numeric array ({exc})") from exc
    if arr.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(arr.shape, shape, strict=True)
    ):
        want_s = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise FusionInputError(f"{name}: expected shape {want_s}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise FusionInputError(f"{name}: non-finite value {arr[tuple(bad)]} at index {tuple(bad)}")
    return arr


def probability(name: str, value: float, *, open_interval: bool = False) -> float:
    """Check that ``value`` is a probability in [0, 1] (or (0, 1) if ``open_interval``)."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise FusionInputError(f"{name}: not a number ({value!r})") from exc
    ok = (0.0 < v < 1.0) if open_interval else (0.0 <= v <= 1.0)
    if not ok or not np.isfinite(v):
        interval = "(0, 1)" if open_interval else "[0, 1]"
        raise FusionInputError(f"{name}: probability {value!r} outside {interval}")
    return v


def positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Check that ``value`` is a finite number > 0 (or >= 0 if ``allow_zero``)."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise FusionInputError(f"{name}: not a number ({value!r})") from exc
    if not np.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        rel = ">= 0" if allow_zero else "> 0"
        raise FusionInputError(f"{name}: must be finite and {rel}, got {value!r}")
    return v


def covariance(name: str, value: object, dim: int) -> np.ndarray:
    """Return a symmetric positive semi-definite (dim, dim) float64 covariance.

    Symmetry is checked to a relative tolerance of 1e-9 and the smallest eigenvalue must
    not be below ``-1e-12`` times the largest; the returned matrix is exactly symmetric.
    """
    cov = finite_array(name, value, (dim, dim))
    scale = max(1.0, float(np.max(np.abs(cov))))
    asym = float(np.max(np.abs(cov - cov.T)))
    if asym > 1e-9 * scale:
        raise FusionInputError(f"{name}: covariance is not symmetric (max |C - C^T| = {asym:.3g})")
    sym = 0.5 * (cov + cov.T)
    eig = np.linalg.eigvalsh(sym)
    if eig[0] < -1e-12 * max(scale, float(eig[-1])):
        raise FusionInputError(
            f"{name}: covariance is not positive semi-definite (smallest eigenvalue {eig[0]:.3g})"
        )
    return sym
