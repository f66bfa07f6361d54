"""Alarms from the grid, paper section 3.4, eq. (16), and their tracking over time.

Every ``period_s`` seconds the cells with probability over a threshold are taken; each
8-connected set ``R`` of them is an alarm, with its mass ``sum p`` and peak ``max p``. Its
position is the probability-weighted mean of eq. (16) and its uncertainty the second moments
("it can be obtained an estimation of the uncertainty on the computed position from the second
order moments of the region R"), computed so that they describe where the fire may be:

1. **The blob, not its cut.** The cells over the threshold are the top of a blob; their
   moments shrink it (a Gaussian blob cut at its half-height keeps a third of its variance).
   The moments are taken over the region's *support*, its catchment: the cells above the
   grid's ``background`` (its prior: a cell at or below it carries no evidence of fire) whose
   steepest-ascent path (each cell to its highest neighbour, 8-connected) reaches ``R``
   within ``_GROW_MAX_CELLS`` steps, with weights ``p - background``. A cell that drains to
   another hill, even one under the threshold, is not part of the blob.
2. **The cell's own extent.** A cell says "fire somewhere in this square": each cell is a
   uniform square on its terrain plane (``res^2 / 12`` per horizontal axis, the slope carrying
   it into ``z``) plus the DEM error, and the support's covariance is that of the mixture of
   those squares (:func:`cell_covariance`). A one-cell alarm has covariance ``res^2 / 12``.
3. **The grid's border.** Where the support touches the border, the blob goes on outside,
   unseen. The missing part is completed by central symmetry about the blob's peak (the vertex
   of a quadratic fitted to the log-weights around the top cell; on a saturated plateau, the
   centre of its cells within 0.5 of the top log-odds): each support cell
   whose mirror image falls outside the grid adds that image with its weight. For a centrally
   symmetric blob (a Gaussian at any orientation) cut by one border this restores the mean and
   covariance; in a corner only the quadrant opposite the inside one comes back (covariance
   within ~30 %), and a saturated plateau cut by the border keeps a bias (its peak is
   ill-defined).

With ``background=None`` the statistics are eq. (16) as written: the cells of ``R`` weighted
by ``p``, their centres as points.

Tracking rule (:class:`AlarmTracker`):

1. *Association.* A region takes the id of the live alarm (status raised or confirmed) with
   which it shares the most cells at the previous evaluation (ties: the older id). A region that
   shares no cells takes the id of the nearest live alarm whose last position lies within
   ``gate_m`` (horizontal distance), if that alarm is not taken yet. Otherwise it is a new alarm
   with a new id (ids are never reused) and status ``raised``.
2. *Confirmation.* A raised alarm becomes ``confirmed`` once its peak probability is at least
   ``confirm_probability`` at ``confirm_evaluations`` consecutive evaluations.
3. *Discarding.* A live alarm matched by no region (its cells all fell below the threshold,
   i.e. the fleet's evidence discarded it) becomes ``discarded``; so does one whose region
   merged into another alarm's (``merged_into`` names the survivor). Discarded is final.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import cv2
import numpy as np

from fusion._validation import positive, probability
from fusion.errors import FusionInputError
from fusion.logodds import logit

_GROW_MAX_CELLS = 50  # the support reaches at most this many cells beyond its region
_PEAK_BAND = 0.5  # log-odds below the top that still count as the peak (border completion)
_BACKGROUND_MARGIN = 1e-3  # log-odds above the background for a cell to join a support


@dataclass(frozen=True, eq=False)
class AlarmRegion:
    """One connected high-probability region of the grid (eq. 16).

    Attributes:
        cells: (n,) flat indices (``row * nx + col``) of the region's cells (over threshold).
        mean_m: (3,) position estimate, world metres (eq. 16 over the support).
        covariance_m2: (3, 3) covariance of the fire's position, m^2 (module docstring).
        mass: sum of the region's cell probabilities (expected number of burning cells).
        peak: largest cell probability.
        support_cells: number of cells the moments were taken over (region and its slopes).
        at_border: whether the support touches the grid's border (completed by symmetry).
    """

    cells: np.ndarray
    mean_m: np.ndarray
    covariance_m2: np.ndarray
    mass: float
    peak: float
    support_cells: int = 0
    at_border: bool = False

    @property
    def n_cells(self) -> int:
        """Number of cells in the region."""
        return int(self.cells.size)


def cell_covariance(
    resolution_m: float, gradient_x: np.ndarray, gradient_y: np.ndarray, elevation_sigma_m: float
) -> np.ndarray:
    """Covariances (N, 3, 3) of a point uniform over each cell on its terrain plane.

    Horizontal variance ``res^2 / 12`` per axis; ``z = z_i + g . dxy`` carries it into the
    vertical (``[[s2, 0, gx s2], [0, s2, gy s2], [gx s2, gy s2, |g|^2 s2 + sigma_z^2]]``).
    """
    s2 = resolution_m**2 / 12.0
    gx = np.asarray(gradient_x, dtype=np.float64)
    gy = np.asarray(gradient_y, dtype=np.float64)
    out = np.zeros((gx.size, 3, 3))
    out[:, 0, 0] = out[:, 1, 1] = s2
    out[:, 0, 2] = out[:, 2, 0] = gx * s2
    out[:, 1, 2] = out[:, 2, 1] = gy * s2
    out[:, 2, 2] = (gx * gx + gy * gy) * s2 + elevation_sigma_m**2
    return out


def _catchments(logodds: np.ndarray, labels: np.ndarray, background: float) -> np.ndarray:
    """Region label (1..n) of every cell that drains to a region, 0 elsewhere: (ny, nx) int32.

    A cell above ``background`` (log-odds compared with a margin of ``_BACKGROUND_MARGIN``, so
    that cells left at the prior, whose float32 round trip may land a hair above it, never
    join) points to its highest neighbour when that one is higher; following the pointers
    for at most ``_GROW_MAX_CELLS`` steps, it joins the region it reaches. Cells whose path
    ends on a lower hill (a local maximum under the threshold) join none. All regions at
    once, over the cells above the background only.
    """
    ny, nx = logodds.shape
    out = labels.copy()
    cand = np.flatnonzero(
        (logodds.ravel() > float(logit(background)) + _BACKGROUND_MARGIN) & (labels.ravel() == 0)
    )
    if cand.size == 0:
        return out
    padded = np.pad(logodds, 1, mode="constant", constant_values=-np.inf)
    r, c = np.divmod(cand, nx)
    best = np.full(cand.size, -np.inf, dtype=logodds.dtype)
    target = np.full(cand.size, -1, dtype=np.intp)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            v = padded[r + 1 + dr, c + 1 + dc]
            take = v > best
            best = np.where(take, v, best)
            target = np.where(take, (r + dr) * nx + (c + dc), target)
    uphill = best > logodds.ravel()[cand]
    pointer = np.full(ny * nx, -1, dtype=np.intp)
    pointer[cand[uphill]] = target[uphill]
    flat_out = out.ravel()
    walking, at = cand[uphill], target[uphill]
    for _ in range(_GROW_MAX_CELLS):
        if walking.size == 0:
            break
        found = flat_out[at]
        hit = found > 0
        flat_out[walking[hit]] = found[hit]
        nxt = pointer[at[~hit]]
        more = nxt >= 0
        walking, at = walking[~hit][more], nxt[more]
    return out


def _grouped_moments(
    xyz: np.ndarray, w: np.ndarray, starts: np.ndarray, cell_cov: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Weighted means (k, 3) and covariances (k, 3, 3) of consecutive groups of points.

    Groups start at ``starts``; moments are taken about each group's first point (small
    numbers, no cancellation), then centred. ``cell_cov`` (n, 3, 3), when given, adds each
    point's own covariance: the covariance of the mixture of the points' distributions.
    """
    sizes = np.diff(np.append(starts, w.size))
    total = np.add.reduceat(w, starts)
    d = xyz - np.repeat(xyz[starts], sizes, axis=0)
    m1 = np.add.reduceat(w[:, None] * d, starts) / total[:, None]
    m2 = np.add.reduceat(w[:, None, None] * d[:, :, None] * d[:, None, :], starts)
    if cell_cov is not None:
        m2 += np.add.reduceat(w[:, None, None] * cell_cov, starts)
    return xyz[starts] + m1, m2 / total[:, None, None] - m1[:, :, None] * m1[:, None, :]


def _peak(xyz: np.ndarray, w: np.ndarray, l: np.ndarray, res: float) -> np.ndarray:
    """The blob's peak (3,): the vertex of a quadratic fitted to ``log w`` near the top cell.

    The fit uses the support cells within two cells of the top one (least squares, six
    coefficients); it stands when the fitted surface is a proper maximum near the top cell.
    Otherwise (a saturated plateau, too few cells) the peak is the weighted centre of the
    cells within ``_PEAK_BAND`` of the top log-odds.
    """
    k = int(np.argmax(l))
    d = (xyz[:, :2] - xyz[k, :2]) / res
    near = np.max(np.abs(d), axis=1) <= 2.0 + 1e-9
    top = l >= l.max() - _PEAK_BAND
    fallback = (w[top, None] * xyz[top]).sum(axis=0) / w[top].sum()
    if near.sum() >= 8 and np.all(w[near] > 0.0):
        x, y = d[near, 0], d[near, 1]
        a = np.column_stack([np.ones_like(x), x, y, x * x, x * y, y * y])
        coef, *_ = np.linalg.lstsq(a, np.log(w[near]), rcond=None)
        hess = np.array([[2.0 * coef[3], coef[4]], [coef[4], 2.0 * coef[5]]])
        if np.all(np.linalg.eigvalsh(hess) < -1e-3):
            vertex = np.linalg.solve(hess, -coef[1:3])
            if np.max(np.abs(vertex)) <= 1.5:
                peak = fallback.copy()
                peak[:2] = xyz[k, :2] + res * vertex
                return peak
    return fallback


def _completed(
    xyz: np.ndarray, w: np.ndarray, l: np.ndarray, cell_cov: np.ndarray, geometry
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A border-cut support completed by central symmetry about its peak (module docstring).

    Each point whose mirror image about the peak falls outside the grid adds that image with
    its weight and cell covariance; returns the extended ``(xyz, w, cell_cov)``.
    """
    ny, nx = geometry.shape
    res = geometry.resolution_m
    mirror = 2.0 * _peak(xyz, w, l, res) - xyz
    lo = np.asarray(geometry.origin_m)
    hi = lo + res * np.array([nx, ny])
    out = np.any((mirror[:, :2] < lo) | (mirror[:, :2] >= hi), axis=1)
    return (
        np.concatenate([xyz, mirror[out]]),
        np.concatenate([w, w[out]]),
        np.concatenate([cell_cov, cell_cov[out]]),
    )


def _support_statistics(
    logodds: np.ndarray, labels: np.ndarray, region_labels: np.ndarray, geometry, background: float
) -> list[tuple[np.ndarray, np.ndarray, int, bool]]:
    """Mean, covariance, support size and border flag of every region (module docstring).

    All regions are summed at once over their supports; the few whose support touches the
    grid's border are completed by symmetry and summed again on their own.
    """
    ny, nx = logodds.shape
    basin = _catchments(logodds, labels, background).ravel()
    cells = np.flatnonzero(basin)
    cells = cells[np.argsort(basin[cells], kind="stable")]
    edges = np.searchsorted(basin[cells], np.arange(1, int(labels.max()) + 2))
    gr, gc = np.divmod(cells, nx)
    l = logodds.ravel()[cells].astype(np.float64)
    w = 1.0 / (1.0 + np.exp(-l)) - background
    res, (x0, y0) = geometry.resolution_m, geometry.origin_m
    xyz = np.column_stack(
        [x0 + (gc + 0.5) * res, y0 + (gr + 0.5) * res, geometry.elevation_m[gr, gc]]
    )
    gx, gy = geometry.elevation_gradient
    ccov = cell_covariance(res, gx[gr, gc], gy[gr, gc], geometry.elevation_sigma_m)
    starts = edges[:-1]
    edge_cell = (gr == 0) | (gc == 0) | (gr == ny - 1) | (gc == nx - 1)
    at_border = np.maximum.reduceat(edge_cell, starts)
    mean, cov = _grouped_moments(xyz, w, starts, ccov)
    out = []
    for label in region_labels.tolist():
        k = label - 1
        part = slice(starts[k], edges[k + 1])
        if at_border[k]:
            done = _completed(xyz[part], w[part], l[part], ccov[part], geometry)
            (m,), (c,) = _grouped_moments(done[0], done[1], np.zeros(1, np.intp), done[2])
            out.append((m, c, int(edges[k + 1] - starts[k]), True))
        else:
            out.append((mean[k], cov[k], int(edges[k + 1] - starts[k]), False))
    return out


def extract_alarms(
    logodds: np.ndarray,
    cell_xyz: np.ndarray | None,
    threshold: float,
    geometry=None,
    background: float | None = None,
) -> list[AlarmRegion]:
    """Connected regions over ``threshold`` and their eq. (16) statistics.

    Args:
        logodds: (ny, nx) cell log-odds.
        cell_xyz: (ny, nx, 3) cell centres, or None to take them from ``geometry``; only
            used with ``background=None``.
        threshold: probability threshold in (0, 1).
        geometry: a :class:`fusion.grid.GridGeometry`, used when ``cell_xyz`` is None and
            always with ``background``.
        background: probability of a cell without evidence (the grid's prior): the
            statistics of the region's support, its cells' extent and the border completion
            (module docstring). None: eq. (16) as written, over ``R`` with weights ``p``.

    Returns:
        Regions ordered by decreasing mass.
    """
    thr = probability("alarms.threshold", threshold, open_interval=True)
    if background is not None:
        bg = probability("alarms.background", background, open_interval=True)
        if bg >= thr:
            raise FusionInputError(f"alarms.background: {bg} must be below the threshold {thr}")
        if geometry is None:
            raise FusionInputError("alarms.background: needs the grid's geometry")
    mask = (logodds > np.float32(logit(thr))).astype(np.uint8)
    n_labels, labels = cv2.connectedComponents(mask, connectivity=8, ltype=cv2.CV_32S)
    if n_labels <= 1:
        return []
    flat = np.flatnonzero(mask)
    lab = labels.ravel()[flat]
    p = 1.0 / (1.0 + np.exp(-logodds.ravel()[flat].astype(np.float64)))
    if cell_xyz is not None:
        xyz = cell_xyz.reshape(-1, 3)[flat]
    else:
        nx = logodds.shape[1]
        r, c = np.divmod(flat, nx)
        res, (x0, y0) = geometry.resolution_m, geometry.origin_m
        xyz = np.column_stack(
            [x0 + (c + 0.5) * res, y0 + (r + 0.5) * res, geometry.elevation_m.ravel()[flat]]
        )
    order = np.argsort(lab, kind="stable")
    lab, flat, p, xyz = lab[order], flat[order], p[order], xyz[order]
    starts = np.searchsorted(lab, np.arange(1, n_labels))
    ends = np.append(starts[1:], lab.size)
    mass = np.add.reduceat(p, starts)
    peak = np.maximum.reduceat(p, starts)
    if background is None:  # eq. (16) as written: the region's cells, weights p
        mean, cov = _grouped_moments(xyz, p, starts)
        stats = [
            (mean[k], cov[k], e - s, False)
            for k, (s, e) in enumerate(zip(starts.tolist(), ends.tolist(), strict=True))
        ]
    else:
        stats = _support_statistics(logodds, labels, lab[starts], geometry, bg)
    regions = [
        AlarmRegion(flat[s:e], mean, cov, float(mass[k]), float(peak[k]), n_support, at_border)
        for k, (s, e, (mean, cov, n_support, at_border)) in enumerate(
            zip(starts.tolist(), ends.tolist(), stats, strict=True)
        )
    ]
    regions.sort(key=lambda a: -a.mass)
    return regions


class AlarmStatus(enum.Enum):
    """Life cycle of a tracked alarm (module docstring)."""

    RAISED = "raised"
    CONFIRMED = "confirmed"
    DISCARDED = "discarded"


@dataclass(eq=False)
class Alarm:
    """A tracked alarm with a stable id.

    Attributes:
        id: stable identifier (never reused).
        status: raised, confirmed or discarded.
        region: the latest region (None once discarded).
        raised_s: grid time of the first evaluation that saw it.
        history: ``(time_s, mean_m, covariance_m2, mass, peak)`` at each evaluation it was seen.
        merged_into: id of the alarm that absorbed it, if discarded by a merge.
    """

    id: int
    status: AlarmStatus
    region: AlarmRegion | None
    raised_s: float
    history: list[tuple[float, np.ndarray, np.ndarray, float, float]] = field(default_factory=list)
    merged_into: int | None = None
    _streak: int = 0

    @property
    def live(self) -> bool:
        """Raised or confirmed."""
        return self.status is not AlarmStatus.DISCARDED


@dataclass(frozen=True)
class AlarmConfig:
    """Parameters of alarm extraction and tracking.

    Attributes:
        threshold: probability over which a cell belongs to an alarm region.
        period_s: ``T``, the time between evaluations, seconds.
        confirm_probability: peak probability needed for confirmation.
        confirm_evaluations: consecutive evaluations at or over ``confirm_probability``.
        gate_m: association gate for regions that share no cells, metres.
    """

    threshold: float = 0.5
    period_s: float = 1.0
    confirm_probability: float = 0.95
    confirm_evaluations: int = 3
    gate_m: float = 10.0

    def __post_init__(self) -> None:
        probability("alarms.threshold", self.threshold, open_interval=True)
        positive("alarms.period_s", self.period_s, allow_zero=True)
        probability("alarms.confirm_probability", self.confirm_probability, open_interval=True)
        if int(self.confirm_evaluations) < 1:
            raise FusionInputError(f"alarms.confirm_evaluations: {self.confirm_evaluations} < 1")
        positive("alarms.gate_m", self.gate_m, allow_zero=True)


class AlarmTracker:
    """Evaluates alarms every ``period_s`` of grid time and tracks them (module docstring)."""

    def __init__(self, config: AlarmConfig | None = None) -> None:
        """Start with no alarms; the first call to :meth:`update` evaluates."""
        self.config = config or AlarmConfig()
        self.alarms: dict[int, Alarm] = {}
        self._next_id = 1
        self._last_eval_s: float | None = None

    @property
    def live(self) -> list[Alarm]:
        """Alarms raised or confirmed, by id."""
        return [a for a in self.alarms.values() if a.live]

    def due(self, time_s: float) -> bool:
        """Whether an evaluation is due at ``time_s``."""
        return (
            self._last_eval_s is None or time_s - self._last_eval_s >= self.config.period_s - 1e-9
        )

    def update(self, grid, force: bool = False) -> list[Alarm]:
        """Evaluate the grid if ``period_s`` has elapsed (or ``force``); returns live alarms."""
        if not (force or self.due(grid.time_s)):
            return self.live
        self._last_eval_s = grid.time_s
        regions = extract_alarms(
            grid.logodds,
            None,
            self.config.threshold,
            grid.geometry,
            background=min(grid.config.prior, 0.5 * self.config.threshold),
        )
        self._associate(regions, grid.time_s)
        return self.live

    def _associate(self, regions: list[AlarmRegion], time_s: float) -> None:
        live = self.live
        owner: dict[int, int] = {}
        for alarm in live:
            assert alarm.region is not None
            for c in alarm.region.cells.tolist():
                owner[c] = alarm.id
        taken: dict[int, int] = {}  # alarm id -> index of the region that took it
        assigned: list[int | None] = [None] * len(regions)
        # 1. overlap, larger regions first
        for i, reg in enumerate(regions):
            ids = [owner[c] for c in reg.cells.tolist() if c in owner]
            if not ids:
                continue
            counts = np.bincount(ids)
            for aid in np.argsort(-counts, kind="stable"):
                if counts[aid] == 0:
                    break
                if int(aid) not in taken:
                    assigned[i] = int(aid)
                    taken[int(aid)] = i
                    break
        # 1b. gate for regions sharing no cells
        for i, reg in enumerate(regions):
            if assigned[i] is not None:
                continue
            best, best_d = None, self.config.gate_m
            for alarm in live:
                if alarm.id in taken:
                    continue
                assert alarm.region is not None
                dist = float(np.hypot(*(alarm.region.mean_m[:2] - reg.mean_m[:2])))
                if dist <= best_d:
                    best, best_d = alarm.id, dist
            if best is not None:
                assigned[i] = best
                taken[best] = i
        # 3. discard unmatched live alarms (merged when their cells went to another alarm)
        for alarm in live:
            if alarm.id in taken:
                continue
            assert alarm.region is not None
            merged = None
            for i, reg in enumerate(regions):
                if assigned[i] is not None and np.intersect1d(reg.cells, alarm.region.cells).size:
                    merged = assigned[i]
                    break
            alarm.status, alarm.merged_into, alarm.region = AlarmStatus.DISCARDED, merged, None
        # new alarms, then update matched ones (2. confirmation)
        for i, reg in enumerate(regions):
            if assigned[i] is None:
                aid = self._next_id
                self._next_id += 1
                self.alarms[aid] = Alarm(aid, AlarmStatus.RAISED, reg, time_s)
                assigned[i] = aid
            alarm = self.alarms[assigned[i]]
            alarm.region = reg
            alarm.history.append((time_s, reg.mean_m, reg.covariance_m2, reg.mass, reg.peak))
            alarm._streak = alarm._streak + 1 if reg.peak >= self.config.confirm_probability else 0
            if (
                alarm.status is AlarmStatus.RAISED
                and alarm._streak >= self.config.confirm_evaluations
            ):
                alarm.status = AlarmStatus.CONFIRMED
