"""Log-odds arithmetic of the Bernoulli fire cells.

Each cell ``i`` holds ``l_i = log(p(h_i) / (1 - p(h_i)))``. In log-odds the Bayes update of
eqs. (2)-(3) becomes an addition of the log likelihood ratio
``log p(S|h_i) - log p(S|~h_i)`` (the normaliser eta cancels), and independent sensors at one
instant (eq. 6) add their ratios. Values are clamped to ``[l_min, l_max]`` so no cell ever reaches
probability 0 or 1, from which no later evidence could bring it back.

Increments are kept *before* clamping (:class:`LogOddsIncrement`), so that an update computed
on one vehicle can be sent and added to another grid (the paper's distributed conclusion).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusion._validation import probability
from fusion.errors import FusionInputError

#: dtype of stored log-odds: float32 halves memory traffic on the hot paths; its resolution
#: (~1e-6 at |l| = 10) is far below any meaningful change in probability.
LOGODDS_DTYPE = np.float32


def logit(p: np.ndarray | float) -> np.ndarray:
    """Log-odds of probabilities in (0, 1); elementwise, float64 unless given float32."""
    p = np.asarray(p)
    return np.log(p) - np.log1p(-p)


def sigmoid(l: np.ndarray | float) -> np.ndarray:
    """Probability of log-odds (inverse of :func:`logit`), computed without overflow."""
    l = np.asarray(l)
    return np.exp(-np.logaddexp(0.0, -l)).astype(np.result_type(l, np.float32))


def bounds_from_probability(p_min: float, p_max: float) -> tuple[float, float]:
    """Log-odds clamp bounds from probability bounds ``0 < p_min < p_max < 1``."""
    lo = probability("bounds.p_min", p_min, open_interval=True)
    hi = probability("bounds.p_max", p_max, open_interval=True)
    if not lo < hi:
        raise FusionInputError(f"bounds: p_min={p_min} must be < p_max={p_max}")
    l_lo, l_hi = float(logit(lo)), float(logit(hi))
    # Store as float32-representable values strictly inside (0, 1) after a round trip.
    return float(np.float32(l_lo)), float(np.float32(l_hi))


def add_clamped(logodds: np.ndarray, increment: np.ndarray, lo: float, hi: float) -> None:
    """In place: ``logodds += increment`` then clamp to ``[lo, hi]`` (eq. 2 in log form).

    ``logodds`` and ``increment`` have equal shapes (a window of the grid and its update).
    """
    # A finite float64 increment beyond float32's range becomes +-inf here and is clamped
    # next; no warning may interrupt between the two steps.
    with np.errstate(over="ignore", invalid="ignore"):
        np.add(logodds, increment, out=logodds, casting="unsafe")
    np.clip(logodds, lo, hi, out=logodds)


@dataclass(frozen=True)
class LogOddsIncrement:
    """An update of a rectangular window of a grid, before clamping.

    Attributes:
        time_s: time stamp of the reading(s) that produced it (grid clock, seconds).
        row0: first grid row of the window.
        col0: first grid column of the window.
        values: (h, w) float32 log likelihood ratios; 0 where the reading says nothing.
        source: free-form label of the producing sensor (for logs and network messages).
    """

    time_s: float
    row0: int
    col0: int
    values: np.ndarray
    source: str = ""

    @property
    def window(self) -> tuple[slice, slice]:
        """Row and column slices of the window in the grid."""
        h, w = self.values.shape
        return slice(self.row0, self.row0 + h), slice(self.col0, self.col0 + w)

    @staticmethod
    def empty(time_s: float, source: str = "") -> LogOddsIncrement:
        """An increment that changes nothing (a reading with nothing in view)."""
        return LogOddsIncrement(time_s, 0, 0, np.zeros((0, 0), LOGODDS_DTYPE), source)
