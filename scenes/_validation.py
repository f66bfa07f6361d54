"""Small input checks shared by the scenes modules.

Each module raises its own error type (``CameraError``, ``FlightError``, ...), so the checks
take it as an argument; the messages name the field and the value, in one wording everywhere.
"""

from __future__ import annotations

import math


def finite(name: str, value: object, error: type[Exception]) -> float:
    """``value`` as a finite float, or ``error`` naming ``name``."""
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise error(f"{name}: need a number, got {value!r}") from exc
    if not math.isfinite(v):
        raise error(f"{name}: must be finite, got {value!r}")
    return v


def positive(
    name: str, value: object, error: type[Exception], *, allow_zero: bool = False
) -> float:
    """``value`` as a finite float ``> 0`` (``>= 0`` with ``allow_zero``), or ``error``."""
    v = finite(name, value, error)
    if v < 0.0 or (v == 0.0 and not allow_zero):
        raise error(f"{name}: must be finite and {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return v
