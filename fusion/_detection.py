"""Shared parts of the binary-detector models (private): eqs. (8)-(9) and their validation."""

from __future__ import annotations

import numpy as np

from fusion._validation import positive, probability
from fusion.errors import FusionInputError

#: Default clip of P_D, P_F to ``[epsilon, 1 - epsilon]``: Table 1 prints whole per cent, so a
#: rate printed as 100 % (0 %) may hide a miss (false-alarm) rate up to 0.5 %; the clip takes
#: that largest rate the table allows (see :mod:`fusion.camera`).
TABLE_1_EPSILON = 0.005


def validate_detector(
    prefix: str, p_d: float, p_f: float, p_edge: float | None, taper: float, epsilon: float
) -> None:
    """Check the calibration fields shared by the fire sensor and the cameras."""
    probability(f"{prefix}.p_d", p_d)
    probability(f"{prefix}.p_f", p_f)
    if p_edge is not None:
        probability(f"{prefix}.p_edge", p_edge)
    positive(f"{prefix}.taper_exponent", taper)
    eps = positive(f"{prefix}.epsilon", epsilon)
    if eps >= 0.5:
        raise FusionInputError(f"{prefix}.epsilon: {eps} must be < 0.5")


def tapered_probabilities(
    p_d: float, p_f: float, p_edge: float, confidence: np.ndarray, epsilon: float
) -> tuple[np.ndarray, np.ndarray]:
    """``P_D(x) = P_D - w_D`` and ``P_F(x) = P_F - w_F`` (eqs. 8-9) from a confidence in [0, 1].

    ``w = (1 - c) (P - P_edge)``: both move linearly from their calibrated values (``c = 1``)
    to ``P_edge`` (``c = 0``). Both are clipped to ``[epsilon, 1 - epsilon]``. The same
    expression is used for both, so equal ``P_D`` and ``P_F`` give bit-identical values.
    """
    lo, hi = epsilon, 1.0 - epsilon
    pd = np.clip(p_edge + confidence * (p_d - p_edge), lo, hi)  # eq. (8)
    pf = np.clip(p_edge + confidence * (p_f - p_edge), lo, hi)  # eq. (9)
    return pd, pf
