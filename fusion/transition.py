"""Transition model of the prediction step, eq. (5): a fire front that moves at its rate.

Eq. (5) predicts each cell from the previous grid through transition probabilities
``p(h_{i,k+1} | h_{j,k})`` between neighbouring cells; the paper smooths isotropically and notes
that wind and slope may be included. The model here is derived from what a fire does rather
than from a smoothing kernel.

**The event.** Cell ``i`` burns at ``t + delta`` if it burned at ``t`` or if the fire reached
it from a burning neighbour ``j`` during ``delta``: ``h_i' = h_i OR (h_j AND reach_ij)`` over
the 8 neighbours. A single spreading fire burns a *connected, growing* footprint, so the events
"``j`` burns" along the way out from the fire are nested (whoever burns farther out, burns
nearer in too). For nested events the probability of a union is the largest of them, the
Frechet-Hoeffding lower bound ``P(A or B) >= max(P(A), P(B))``, attained exactly. The noisy-OR
``1 - prod_j (1 - a_ij p_j)`` is the opposite assumption (neighbours burn independently): its
independent paths add up and its front runs several times too fast (a trial at ``R0 = 0.1``
m/s reached 12 m after 25 s instead of 2.5 m). A linear smoothing ``sum_j a_ij p_j`` is
diffusion: a front that moves as ``sqrt(t)``, not at a rate.

**The prediction (eq. 5).** With the fire crossing from ``j`` to ``i`` in ``l_ij / R_ij``
seconds (``l_ij`` the centre distance, ``R_ij`` the rate of spread in that direction), the
fraction of the step ``j -> i`` that the front covers in a sub-step ``delta`` is
``a_ij = delta R_ij / l_ij`` and, with the cell's probability read as linear between
centres (the front lies between them), one sub-step is

    p_i' = p_i + max_j a_ij (p_j - p_i)^+                          (eq. 5, upwind form)

a convex combination ``(1 - a) p_i + a p_j`` with the single upwind neighbour ``j`` that feeds
``i`` most, i.e. eq. (5) with transition probabilities that depend on the grid. It is the
first-order upwind (Godunov) scheme of the level-set equation ``dp/dt = R(n) |grad p|`` used
for fire fronts (Mallet, Keyes and Fendell 2009, *Computers & Mathematics with Applications*
58; Mandel et al. 2011, *Geosci. Model Dev.* 4, WRF-SFIRE): every level set of ``p`` moves
outward along its normal ``n`` at the speed ``max_j R_j (e_j . n)^+``, with ``e_j`` the unit
vector of the step ``j -> i``. In the 8 neighbour directions that is exactly ``R_j``; in
between it is at least ``R cos(22.5 deg) = 0.924 R`` (isotropic case), so the front of a
point fire is the octagon through the 8 points ``R_j t e_j``. The scheme smears the front
(numerical diffusion: the profile along the front's normal widens as the square root of the
distance run, ``sqrt(x l)``) but moves its ``p = 1/2`` level at ``R``; measured by
``firebench bench fusion`` (``spread.front_speed_over_r0``) and tested in eight directions.

**Rates.** ``R_ij = R0 exp(c_w U cos(psi_ij)) exp(c_s slope_ij_deg)`` with ``psi_ij`` the angle
between the step ``j -> i`` and the direction the wind blows to (speed ``U``), and
``slope_ij_deg`` the terrain angle climbing from ``j`` to ``i``. Front speeds are therefore
``R0 exp(c_w U)`` downwind and ``R0 exp(-c_w U)`` upwind (ratio ``exp(2 c_w U)``) as long as
the upwind vertex stays on the octagon (``c_w U <= ln(sqrt 2) / (1 - cos 45 deg) = 1.18``;
beyond it the diagonal neighbours carry the upwind front, a little faster). The slope factor's
default ``c_s = ln(2) / 10`` per degree is McArthur's rule that a fire's rate of spread
doubles for every 10 degrees of upslope (and halves downslope); on slopes ``l_ij`` is the
distance along the terrain surface, so ``R`` is a speed over the ground, as a rate of spread
is measured.

**Properties.** A uniform grid is left bit-identical, and so is every cell with no higher
neighbour (a background never drifts, whatever the mission's length); a cell never goes down
(a fire keeps burning within a mission) and never exceeds the largest probability of its
neighbourhood, so prediction alone cannot raise an alarm that the evidence has not already
raised: over a 30-minute mission a bump of the background grows in area by ``R0`` times 30
minutes around it, never in height. ``dt = 0`` is the identity. Long steps are split into
sub-steps with ``a_ij <= 1/4`` (the scheme is stable up to 1; at 1/4 one long step and many
short ones put the front within ~0.1 m of each other, where near 1 the front moves in
whole-cell jumps); the split stops early once no cell has a higher neighbour. A gap longer
than twice the time the front needs to cross the grid (:func:`crossing_time_s`) takes the
model's closed-form limit, the grid's largest probability everywhere, so the work of a
prediction is bounded by the grid's size whatever the gap.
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
_MAX_STEP_FRACTION = 0.25  # largest a_ij per sub-step (stable up to 1; see predict_steps)
_MCARTHUR_SLOPE_PER_DEG = math.log(2.0) / 10.0  # rate doubles per 10 degrees upslope
_LIMIT_CROSSINGS = 2.0  # gaps past this many crossing times take the closed-form limit
_NEIGHBOURHOOD = np.ones((3, 3), np.uint8)


@dataclass(frozen=True)
class SpreadModel:
    """Parameters of the spread model (see module docstring).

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
        factor = self.wind_coefficient_s_per_m * self.wind_speed_mps
        if factor > 50.0:  # exp(50) ~ 5e21: a rate ratio no fire has
            raise FusionInputError(
                f"spread: wind_coefficient_s_per_m * wind_speed_mps = {factor:.3g} > 50 "
                "(the wind factor exp(c_w U) would overflow the sub-step count)"
            )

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

    def front_speed_mps(self, direction_deg: float, slope_deg: float = 0.0) -> float:
        """Documented front speed of the model towards a compass bearing (module docstring).

        ``R0 exp(c_w U cos(psi)) exp(c_s slope)``, the rate of the neighbour step in that
        direction (:func:`neighbour_rates` takes it from here); ``slope_deg`` is the upslope
        angle along it (when ``slope_aware``).
        """
        to = math.radians(direction_deg)
        wind_to = math.radians(self.wind_from_deg + 180.0)
        cos_psi = math.cos(to - wind_to)
        r = self.rate_of_spread_mps * math.exp(
            self.wind_coefficient_s_per_m * self.wind_speed_mps * cos_psi
        )
        if self.slope_aware:
            r *= math.exp(self.slope_coefficient_per_deg * slope_deg)
        return r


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
        in the order of :data:`NEIGHBOUR_OFFSETS`. On slopes ``l_ij`` is the distance along
        the terrain between the two centres.
    """
    rates = []
    for dr, dc in NEIGHBOUR_OFFSETS:
        east, north = -dc, -dr  # the step source -> target
        bearing = math.degrees(math.atan2(east, north))  # clockwise from north
        flat_rate = model.front_speed_mps(bearing)  # the slope factor comes per cell below
        rates.append(np.full((1, 1), flat_rate / (resolution_m * math.hypot(east, north))))
    out = np.stack(rates)
    if not model.slope_aware:
        return out
    if elevation_m is None:
        raise FusionInputError("spread.slope_aware: needs the grid's elevation_m")
    z = np.asarray(elevation_m, dtype=np.float64)
    zp = np.pad(z, 1, mode="edge")
    ny, nx = z.shape
    factor = np.empty((8, ny, nx))
    for k, (dr, dc) in enumerate(NEIGHBOUR_OFFSETS):
        z_src = zp[1 + dr : 1 + dr + ny, 1 + dc : 1 + dc + nx]
        length = resolution_m * math.hypot(dr, dc)
        rise = z - z_src
        slope_deg = np.degrees(np.arctan(rise / length))
        # map distance -> surface distance: the rate is a speed over the ground
        factor[k] = np.exp(model.slope_coefficient_per_deg * slope_deg) * (
            length / np.hypot(length, rise)
        )
    return out * factor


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
    n_steps, a = crossing_probabilities(rates, dt, logodds.shape)
    predict_steps(logodds, a, n_steps, bounds)


def crossing_time_s(rates: np.ndarray, shape: tuple[int, int]) -> float:
    """Time after which the front has reached every cell from every other, seconds.

    Any cell is at most ``max(ny, nx)`` neighbour steps from any other, and no step takes
    longer than ``1 / min(rates)``: beyond this time the level-set model's solution is the
    grid's largest probability everywhere (the reach of the fire covers the grid). The
    scheme's smeared front gets there later; :func:`crossing_probabilities` takes the limit
    from ``_LIMIT_CROSSINGS`` crossing times on.
    """
    return max(shape) / float(np.min(rates))


def crossing_probabilities(
    rates: np.ndarray, dt_s: float, shape: tuple[int, int] | None = None
) -> tuple[int, np.ndarray]:
    """Sub-step count and per-sub-step fractions ``a_ij`` (float32) for ``dt_s``.

    ``n = 0`` means the gap is beyond ``_LIMIT_CROSSINGS`` times :func:`crossing_time_s` of a
    grid of ``shape``: the prediction is then its limit (every cell takes the grid's largest
    probability). There the farthest cell lies a whole grid behind the scheme's front, many
    of its smearing widths (``sqrt(distance * l)``) on grids of ten cells or more, so the
    scheme itself is within a few per cent of the limit.
    """
    if shape is not None and dt_s >= _LIMIT_CROSSINGS * crossing_time_s(rates, shape):
        return 0, np.zeros_like(rates, dtype=np.float32)
    total = float(np.max(rates))
    n_steps = max(1, math.ceil(dt_s * total / _MAX_STEP_FRACTION))
    return n_steps, np.minimum(rates * (dt_s / n_steps), 1.0).astype(np.float32)


def _groups(a: np.ndarray) -> list[tuple[float, np.ndarray]] | None:
    """Uniform fractions grouped by value: ``[(a, 3x3 footprint of its neighbours)]``.

    Neighbours that share a fraction are one grey dilation of ``p`` (the largest of them);
    None when the fractions vary over the grid.
    """
    if a.shape[1:] != (1, 1):
        return None
    groups: dict[float, np.ndarray] = {}
    for k, (dr, dc) in enumerate(NEIGHBOUR_OFFSETS):
        foot = groups.setdefault(float(a[k, 0, 0]), np.zeros((3, 3), np.uint8))
        foot[1 + dr, 1 + dc] = 1
    return list(groups.items())


def predict_steps(
    logodds: np.ndarray, a: np.ndarray, n_steps: int, bounds: tuple[float, float]
) -> None:
    """``n_steps`` sub-steps of eq. (5) with fractions ``a`` (8, 1|ny, 1|nx); 0: the limit.

    ``max_j a_ij (p_j - p_i)``: neighbours with one fraction (all of them in the isotropic
    model: two groups, the four sides and the four corners) take the largest ``p_j`` of the
    group, a grey dilation; fractions that vary over the grid go neighbour by neighbour. Only
    cells that gain probability are rewritten, so every other cell keeps its log-odds bit
    for bit (no round-off drift of a background).
    """
    if n_steps == 0:  # beyond the crossing time: the fire's reach covers the grid
        logodds[...] = logodds.max()
        return
    groups = _groups(a)
    ny, nx = logodds.shape
    p = np.empty_like(logodds)
    gain = np.empty_like(logodds)
    tmp = np.empty_like(logodds)
    mask = np.empty(logodds.shape, np.uint8)
    for _ in range(n_steps):
        _sigmoid32(logodds, p)
        if groups is not None:
            for g, (frac, foot) in enumerate(groups):  # eq. (5): a (max_j p_j - p), a group
                out = gain if g == 0 else tmp
                cv2.dilate(p, foot, dst=out, borderType=cv2.BORDER_REPLICATE)
                cv2.addWeighted(out, frac, p, -frac, 0.0, dst=out)
                if g:
                    cv2.max(gain, tmp, dst=gain)
        else:
            padded = cv2.copyMakeBorder(p, 1, 1, 1, 1, cv2.BORDER_REPLICATE)  # no inflow
            for k, (dr, dc) in enumerate(NEIGHBOUR_OFFSETS):
                src = padded[1 + dr : 1 + dr + ny, 1 + dc : 1 + dc + nx]
                out = gain if k == 0 else tmp
                cv2.subtract(src, p, dst=out)
                cv2.multiply(out, a[k], dst=out)
                if k:
                    cv2.max(gain, tmp, dst=gain)  # eq. (5): the upwind neighbour
        cv2.compare(gain, 0.0, cv2.CMP_GT, dst=mask)
        if not cv2.countNonZero(mask):
            return
        cv2.add(p, gain, dst=p)
        cv2.min(p, 1.0, dst=p)
        _logit32_inplace(p, tmp)
        # float32 round trip: never below the cell's value, never above its neighbourhood's
        cv2.max(p, logodds, dst=p)
        cv2.dilate(logodds, _NEIGHBOURHOOD, dst=tmp, borderType=cv2.BORDER_REPLICATE)
        cv2.min(p, tmp, dst=p)
        cv2.copyTo(p, mask, dst=logodds)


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
        self.shape = tuple(geometry.shape)  # type: ignore[attr-defined]
        self._cache: tuple[float, int, np.ndarray] | None = None

    def predict(self, logodds: np.ndarray, dt_s: float, bounds: tuple[float, float]) -> None:
        """Eq. (5) in place over ``dt_s`` seconds.

        The sub-step fractions of the last ``dt_s`` are kept: readings at a fixed rate then
        skip recomputing them (which matters for the slope-aware, per-cell model).
        """
        dt = positive("dt_s", dt_s, allow_zero=True)
        if dt == 0.0 or logodds.size == 0:
            return
        if self._cache is None or self._cache[0] != dt:
            self._cache = (dt, *crossing_probabilities(self.rates, dt, self.shape))
        predict_steps(logodds, self._cache[2], self._cache[1], bounds)
