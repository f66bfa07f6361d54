"""Transition models for the prediction step, eq. (5).

Eq. (5) predicts each cell from the previous grid through transition probabilities
``p(h_{i,k+1} | h_{j,k})`` between neighbouring cells. The paper uses an isotropic smoothing
("equal probability of the fire propagating in all directions") and notes that wind and slope
may be included. Here the transition is a *spread kernel* over the 8 neighbours ``j`` of cell
``i``: during a short step ``delta`` a fire at ``j`` crosses into ``i`` with probability
``a_ij = 1 - exp(-delta * R_ij / l_ij)``, where ``l_ij`` is the centre distance and ``R_ij`` a
rate of spread (m/s):

    R_ij = R0 * exp(c_w * U * cos(psi_ij)) * exp(c_s * slope_ij_deg)

with ``psi_ij`` the angle between the direction ``j -> i`` and the direction the wind blows to
(speed ``U``), and ``slope_ij_deg`` the terrain angle climbing from ``j`` to ``i``. The slope
factor's default ``c_s = ln(2)/10`` per degree is McArthur's rule that a fire's rate of spread
doubles for every 10 degrees of upslope (and halves downslope).

The smoothed probability is ``q_i = (1 - sum_j a_ij) p_i + sum_j a_ij p_j`` (eq. 5 with the
weights as transition probabilities). A fire, once there, keeps burning within a mission, so
prediction never lowers a cell: ``p_i' = max(p_i, q_i)``. The model therefore spreads
probability from likely fires to their neighbours (faster downwind and uphill), leaves a
uniform background unchanged, keeps every value within the range of its neighbourhood (so
inside (0, 1)), and is the identity for ``dt = 0``. Long steps are split into sub-steps with
``sum_j a_ij <= 0.5`` so that the result does not depend on how time is sliced beyond the
accuracy of that split.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import cv2
import numpy as np

from fusion._validation import positive
from fusion.errors import FusionInputError

#: Source offsets (drow, dcol) of the 8 neighbours; a source at (r+dr, c+dc) feeds cell (r, c).
NEIGHBOUR_OFFSETS: tuple[tuple[int, int], ...] = (
    (-1, -1),
    (-1, 0),
    (-1, 1),
    (0, -1),
    (0, 1),
    (1, -1),
    (1, 0),
    (1, 1),
)
_MAX_STEP_FRACTION = 0.5  # largest total crossing probability per sub-step
_MCARTHUR_SLOPE_PER_DEG = math.log(2.0) / 10.0  # rate doubles per 10 degrees upslope


@dataclass(frozen=True)
class SpreadModel:
    """Parameters of the spread kernel (see module docstring).

    Attributes:
        rate_of_spread_mps: ``R0``, the no-wind flat-ground rate of spread, m/s (> 0).
        wind_speed_mps: ``U``, wind speed, m/s (>= 0); 0 gives the paper's isotropic model.
        wind_from_deg: meteorological wind direction (where it blows *from*), degrees
            clockwise from north.
        wind_coefficient_s_per_m: ``c_w``, exponential wind factor, s/m.
        slope_aware: use the terrain slope from the grid's DEM.
        slope_coefficient_per_deg: ``c_s``, per degree of slope.
    """

    rate_of_spread_mps: float = 0.02
    wind_speed_mps: float = 0.0
    wind_from_deg: float = 0.0
    wind_coefficient_s_per_m: float = 0.1
    slope_aware: bool = False
    slope_coefficient_per_deg: float = _MCARTHUR_SLOPE_PER_DEG

    def __post_init__(self) -> None:
        positive("spread.rate_of_spread_mps", self.rate_of_spread_mps)
        positive("spread.wind_speed_mps", self.wind_speed_mps, allow_zero=True)
        positive("spread.wind_coefficient_s_per_m", self.wind_coefficient_s_per_m, allow_zero=True)
        positive(
            "spread.slope_coefficient_per_deg", self.slope_coefficient_per_deg, allow_zero=True
        )
        if not math.isfinite(self.wind_from_deg):
            raise FusionInputError(f"spread.wind_from_deg: not finite ({self.wind_from_deg})")

    def to_dict(self) -> dict[str, float]:
        """Plain numbers for saving with a grid."""
        return {k: float(v) for k, v in asdict(self).items()}

    @staticmethod
    def from_dict(values: dict[str, float]) -> SpreadModel:
        """Inverse of :meth:`to_dict`; unknown keys are errors."""
        known = set(SpreadModel.__dataclass_fields__)
        unknown = set(values) - known
        if unknown:
            raise FusionInputError(f"spread: unknown key(s) {sorted(unknown)}")
        kw = dict(values)
        if "slope_aware" in kw:
            kw["slope_aware"] = bool(kw["slope_aware"])
        return SpreadModel(**kw)  # type: ignore[arg-type]


def neighbour_rates(
    model: SpreadModel, resolution_m: float, elevation_m: np.ndarray | None = None
) -> np.ndarray:
    """Crossing rates ``R_ij / l_ij`` (1/s) for the 8 neighbour offsets.

    Args:
        model: spread parameters.
        resolution_m: cell side, metres.
        elevation_m: (ny, nx) cell elevations; required when ``model.slope_aware``.

    Returns:
        (8, 1, 1) float64 rates when the model is uniform over the grid, else (8, ny, nx),
        in the order of :data:`NEIGHBOUR_OFFSETS`.
    """
    phi = math.radians(model.wind_from_deg)
    wind_to = np.array([-math.sin(phi), -math.cos(phi)])  # (east, north) unit vector
    rates = []
    for dr, dc in NEIGHBOUR_OFFSETS:
        step = np.array([-dc, -dr], dtype=np.float64)  # source -> target, (east, north)
        length = resolution_m * float(np.hypot(*step))
        cos_psi = float(step @ wind_to) / float(np.hypot(*step))
        r = model.rate_of_spread_mps * math.exp(
            model.wind_coefficient_s_per_m * model.wind_speed_mps * cos_psi
        )
        rates.append(np.full((1, 1), r / length))
    out = np.stack(rates)
    if not model.slope_aware:
        return out
    if elevation_m is None:
        raise FusionInputError("spread.slope_aware: needs the grid's elevation_m")
    z = np.asarray(elevation_m, dtype=np.float64)
    zp = np.pad(z, 1, mode="edge")
    ny, nx = z.shape
    slope = np.empty((8, ny, nx))
    for k, (dr, dc) in enumerate(NEIGHBOUR_OFFSETS):
        z_src = zp[1 + dr : 1 + dr + ny, 1 + dc : 1 + dc + nx]
        length = resolution_m * math.hypot(dr, dc)
        slope[k] = np.degrees(np.arctan((z - z_src) / length))
    return out * np.exp(model.slope_coefficient_per_deg * slope)


def _sigmoid32(l: np.ndarray, out: np.ndarray) -> np.ndarray:
    np.negative(l, out=out)
    cv2.exp(out, dst=out)
    np.add(out, 1.0, out=out)
    cv2.divide(1.0, out, dst=out)
    return out


def _logit32_inplace(p: np.ndarray, tmp: np.ndarray) -> np.ndarray:
    np.subtract(1.0, p, out=tmp)
    cv2.divide(p, tmp, dst=p)
    cv2.log(p, dst=p)
    return p


def predict(
    logodds: np.ndarray, rates: np.ndarray, dt_s: float, bounds: tuple[float, float]
) -> None:
    """Eq. (5) in place on a float32 log-odds grid (see module docstring).

    Args:
        logodds: (ny, nx) float32 log-odds, updated in place.
        rates: crossing rates from :func:`neighbour_rates`, (8, 1, 1) or (8, ny, nx), 1/s.
        dt_s: elapsed time, seconds (>= 0); 0 leaves ``logodds`` bit-identical.
        bounds: log-odds clamp ``(lo, hi)``.
    """
    dt = positive("dt_s", dt_s, allow_zero=True)
    if dt == 0.0 or logodds.size == 0:
        return
    n_steps, a = crossing_probabilities(rates, dt)
    predict_steps(logodds, a, n_steps, bounds)


def crossing_probabilities(rates: np.ndarray, dt_s: float) -> tuple[int, np.ndarray]:
    """Sub-step count and per-sub-step crossing probabilities ``a_ij`` (float32) for ``dt_s``."""
    total = float(np.max(np.sum(rates, axis=0)))
    n_steps = max(1, math.ceil(dt_s * total / _MAX_STEP_FRACTION))
    return n_steps, (-np.expm1(-rates * (dt_s / n_steps))).astype(np.float32)


def predict_steps(
    logodds: np.ndarray, a: np.ndarray, n_steps: int, bounds: tuple[float, float]
) -> None:
    """``n_steps`` sub-steps of eq. (5) with crossing probabilities ``a`` (8, 1|ny, 1|nx)."""
    uniform = a.shape[1:] == (1, 1)
    p = np.empty_like(logodds)
    q = np.empty_like(logodds)
    tmp = np.empty_like(logodds)
    if uniform:
        kernel = np.zeros((3, 3), np.float32)
        for k, (dr, dc) in enumerate(NEIGHBOUR_OFFSETS):
            kernel[1 + dr, 1 + dc] = a[k, 0, 0]
        kernel[1, 1] = 1.0 - kernel.sum()
    else:
        keep = (1.0 - a.sum(axis=0)).astype(np.float32)
    ny, nx = logodds.shape
    for _ in range(n_steps):
        _sigmoid32(logodds, p)
        if uniform:
            cv2.filter2D(p, -1, kernel, dst=q, borderType=cv2.BORDER_REPLICATE)
        else:
            padded = cv2.copyMakeBorder(p, 1, 1, 1, 1, cv2.BORDER_REPLICATE)
            np.multiply(keep, p, out=q)
            for k, (dr, dc) in enumerate(NEIGHBOUR_OFFSETS):
                src = padded[1 + dr : 1 + dr + ny, 1 + dc : 1 + dc + nx]
                np.multiply(a[k], src, out=tmp)
                np.add(q, tmp, out=q)
        _logit32_inplace(q, tmp)
        np.maximum(logodds, q, out=logodds)  # a fire does not disappear by prediction
        np.clip(logodds, bounds[0], bounds[1], out=logodds)


class Predictor:
    """Holds the crossing rates of a spread model on one grid (they depend on the DEM)."""

    def __init__(self, model: SpreadModel, geometry: object) -> None:
        """Precompute rates for ``geometry`` (a :class:`fusion.grid.GridGeometry`)."""
        self.model = model
        self.rates = neighbour_rates(
            model,
            geometry.resolution_m,  # type: ignore[attr-defined]
            geometry.elevation_m if model.slope_aware else None,  # type: ignore[attr-defined]
        )

        self._cache: tuple[float, int, np.ndarray] | None = None

    def predict(self, logodds: np.ndarray, dt_s: float, bounds: tuple[float, float]) -> None:
        """Eq. (5) in place over ``dt_s`` seconds.

        The crossing probabilities of the last ``dt_s`` are kept: readings at a fixed rate then
        skip recomputing them (which matters for the slope-aware, per-cell model).
        """
        dt = positive("dt_s", dt_s, allow_zero=True)
        if dt == 0.0 or logodds.size == 0:
            return
        if self._cache is None or self._cache[0] != dt:
            self._cache = (dt, *crossing_probabilities(self.rates, dt))
        predict_steps(logodds, self._cache[2], self._cache[1], bounds)
