"""Alarms from the grid, paper section 3.4, eq. (16), and their tracking over time.

Every ``period_s`` seconds the cells with probability over a threshold are taken; each
8-connected set ``R`` of them is an alarm. Its position is the probability-weighted mean of the
cells' 3D centres (eq. 16), its uncertainty the probability-weighted second central moments of
the same cells, plus its mass ``sum p`` and peak ``max p``.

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


@dataclass(frozen=True, eq=False)
class AlarmRegion:
    """One connected high-probability region of the grid (eq. 16).

    Attributes:
        cells: (n,) flat indices (``row * nx + col``) of the region's cells.
        mean_m: (3,) probability-weighted mean position, world metres (eq. 16).
        covariance_m2: (3, 3) probability-weighted covariance of the cell positions, m^2.
        mass: sum of the cells' probabilities (expected number of burning cells).
        peak: largest cell probability.
    """

    cells: np.ndarray
    mean_m: np.ndarray
    covariance_m2: np.ndarray
    mass: float
    peak: float

    @property
    def n_cells(self) -> int:
        """Number of cells in the region."""
        return int(self.cells.size)


def extract_alarms(
    logodds: np.ndarray, cell_xyz: np.ndarray | None, threshold: float, geometry=None
) -> list[AlarmRegion]:
    """Connected regions over ``threshold`` and their eq. (16) statistics.

    Args:
        logodds: (ny, nx) cell log-odds.
        cell_xyz: (ny, nx, 3) cell centres, or None to take them from ``geometry``.
        threshold: probability threshold in (0, 1).
        geometry: a :class:`fusion.grid.GridGeometry`, used when ``cell_xyz`` is None (only the
            region's cells are then evaluated).

    Returns:
        Regions ordered by decreasing mass.
    """
    thr = probability("alarms.threshold", threshold, open_interval=True)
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
    # Moments about each region's first cell (small numbers, no cancellation), then centred.
    ref = np.repeat(xyz[starts], ends - starts, axis=0)
    d = xyz - ref
    m1 = np.add.reduceat(p[:, None] * d, starts) / mass[:, None]
    m2 = np.add.reduceat(p[:, None, None] * d[:, :, None] * d[:, None, :], starts)
    mean = xyz[starts] + m1  # eq. (16): probability-weighted mean of the region
    cov = m2 / mass[:, None, None] - m1[:, :, None] * m1[:, None, :]  # second central moments
    peak = np.maximum.reduceat(p, starts)
    regions = [
        AlarmRegion(flat[s:e], mean[k], cov[k], float(mass[k]), float(peak[k]))
        for k, (s, e) in enumerate(zip(starts.tolist(), ends.tolist(), strict=True))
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
        regions = extract_alarms(grid.logodds, None, self.config.threshold, grid.geometry)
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
