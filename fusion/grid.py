"""The georeferenced fire-probability grid over a digital elevation model (paper section 3).

The 3D terrain surface is discretised by a 2D grid (section 3, first paragraph): cell
``(row, col)`` covers ``x in [x0 + col*res, x0 + (col+1)*res)``, ``y in [y0 + row*res, ...)``
(world ENU metres, row 0 at the south edge) and its 3D centre ``x_i`` takes the elevation of
the DEM at the cell centre. :class:`FireGrid` holds one Bernoulli variable per cell as
log-odds (:mod:`fusion.logodds`) and runs the prediction-update cycle of section 3.1.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Protocol

import numpy as np

from fusion import transition as _transition
from fusion._validation import finite_array, positive, probability
from fusion.alarms import AlarmRegion, extract_alarms
from fusion.errors import FusionInputError, GridFileError
from fusion.logodds import (
    LOGODDS_DTYPE,
    LogOddsIncrement,
    bounds_from_probability,
    logit,
    sigmoid,
)

_FILE_FORMAT_VERSION = 1


def sample_elevation(
    dem_m: np.ndarray, dem_origin_m: Sequence[float], dem_resolution_m: float, xy_m: np.ndarray
) -> np.ndarray:
    """Bilinear elevation of a DEM at world points.

    Args:
        dem_m: (H, W) elevations; sample ``[r, c]`` lies at
            ``(x0 + (c + 0.5) * res, y0 + (r + 0.5) * res)`` (same layout as the grid).
        dem_origin_m: ``(x0, y0)`` south-west corner of the DEM, world metres.
        dem_resolution_m: DEM spacing, metres.
        xy_m: (..., 2) world points; points outside are clamped to the DEM edge.

    Returns:
        (...) float64 elevations, metres.
    """
    dem = np.asarray(dem_m, dtype=np.float64)
    xy = np.asarray(xy_m, dtype=np.float64)
    fc = np.clip((xy[..., 0] - dem_origin_m[0]) / dem_resolution_m - 0.5, 0, dem.shape[1] - 1)
    fr = np.clip((xy[..., 1] - dem_origin_m[1]) / dem_resolution_m - 0.5, 0, dem.shape[0] - 1)
    c0 = np.minimum(np.floor(fc).astype(int), dem.shape[1] - 2) if dem.shape[1] > 1 else 0 * fc
    r0 = np.minimum(np.floor(fr).astype(int), dem.shape[0] - 2) if dem.shape[0] > 1 else 0 * fr
    c0, r0 = np.asarray(c0, int), np.asarray(r0, int)
    c1 = np.minimum(c0 + 1, dem.shape[1] - 1)
    r1 = np.minimum(r0 + 1, dem.shape[0] - 1)
    tc, tr = fc - c0, fr - r0
    top = dem[r0, c0] * (1 - tc) + dem[r0, c1] * tc
    bot = dem[r1, c0] * (1 - tc) + dem[r1, c1] * tc
    return top * (1 - tr) + bot * tr


@dataclass(frozen=True, eq=False)
class GridGeometry:
    """Georeference and terrain of a grid.

    Attributes:
        origin_m: ``(x0, y0)`` world ENU metres of the south-west corner of cell (0, 0).
        resolution_m: cell side, metres.
        elevation_m: (ny, nx) float64 terrain elevation at each cell centre, metres.
        elevation_sigma_m: standard deviation of the DEM error, metres (enters the cell's
            extent in the camera model, section 3.3).
    """

    origin_m: tuple[float, float]
    resolution_m: float
    elevation_m: np.ndarray
    elevation_sigma_m: float = 0.0

    def __post_init__(self) -> None:
        origin = finite_array("geometry.origin_m", self.origin_m, (2,))
        object.__setattr__(self, "origin_m", (float(origin[0]), float(origin[1])))
        object.__setattr__(
            self, "resolution_m", positive("geometry.resolution_m", self.resolution_m)
        )
        elev = finite_array("geometry.elevation_m", self.elevation_m, (None, None))
        if elev.shape[0] < 1 or elev.shape[1] < 1:
            raise FusionInputError(f"geometry.elevation_m: empty grid shape {elev.shape}")
        elev.setflags(write=False)
        object.__setattr__(self, "elevation_m", elev)
        object.__setattr__(
            self,
            "elevation_sigma_m",
            positive("geometry.elevation_sigma_m", self.elevation_sigma_m, allow_zero=True),
        )

    @staticmethod
    def flat(
        origin_m: tuple[float, float], resolution_m: float, shape: tuple[int, int], z_m: float = 0.0
    ) -> GridGeometry:
        """A grid over flat terrain at elevation ``z_m``."""
        return GridGeometry(origin_m, resolution_m, np.full(shape, float(z_m)))

    @staticmethod
    def from_dem(
        dem_m: np.ndarray,
        dem_origin_m: tuple[float, float],
        dem_resolution_m: float,
        *,
        origin_m: tuple[float, float],
        resolution_m: float,
        shape: tuple[int, int],
        elevation_sigma_m: float = 0.0,
    ) -> GridGeometry:
        """A grid whose cell elevations are sampled bilinearly from a DEM of any spacing."""
        tmp = GridGeometry.flat(origin_m, resolution_m, shape)
        z = sample_elevation(dem_m, dem_origin_m, dem_resolution_m, tmp.cell_xy())
        return GridGeometry(origin_m, resolution_m, z, elevation_sigma_m)

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``: rows (northward) and columns (eastward)."""
        return self.elevation_m.shape  # type: ignore[return-value]

    @cached_property
    def elevation_range_m(self) -> tuple[float, float]:
        """Minimum and maximum cell elevation, metres."""
        return float(self.elevation_m.min()), float(self.elevation_m.max())

    @cached_property
    def elevation_gradient(self) -> tuple[np.ndarray, np.ndarray]:
        """``(dz/dx, dz/dy)``: (ny, nx) float64 terrain slope components (dimensionless)."""
        ny, nx = self.shape
        gy = (
            np.gradient(self.elevation_m, self.resolution_m, axis=0)
            if ny > 1
            else np.zeros(self.shape)
        )
        gx = (
            np.gradient(self.elevation_m, self.resolution_m, axis=1)
            if nx > 1
            else np.zeros(self.shape)
        )
        return gx, gy

    def cell_xy(self, rows: slice = slice(None), cols: slice = slice(None)) -> np.ndarray:
        """World ``(x, y)`` of the cell centres of a window: (h, w, 2) float64 metres."""
        ny, nx = self.shape
        r = np.arange(ny)[rows]
        c = np.arange(nx)[cols]
        x = self.origin_m[0] + (c + 0.5) * self.resolution_m
        y = self.origin_m[1] + (r + 0.5) * self.resolution_m
        xx, yy = np.meshgrid(x, y)
        return np.stack([xx, yy], axis=-1)

    def cell_xyz(self, rows: slice = slice(None), cols: slice = slice(None)) -> np.ndarray:
        """3D cell centres ``x_i`` of a window: (h, w, 3) float64 world metres."""
        xy = self.cell_xy(rows, cols)
        return np.concatenate([xy, self.elevation_m[rows, cols][..., None]], axis=-1)

    def window_from_xy_bounds(
        self, x_min: float, x_max: float, y_min: float, y_max: float
    ) -> tuple[slice, slice] | None:
        """Smallest window of cells whose centres may lie in a world rectangle, or None.

        The rectangle is padded by one cell so that callers may use loose bounds safely.
        """
        res, (x0, y0) = self.resolution_m, self.origin_m
        ny, nx = self.shape
        c0 = max(int(np.floor((x_min - x0) / res - 0.5)) - 1, 0)
        c1 = min(int(np.ceil((x_max - x0) / res - 0.5)) + 2, nx)
        r0 = max(int(np.floor((y_min - y0) / res - 0.5)) - 1, 0)
        r1 = min(int(np.ceil((y_max - y0) / res - 0.5)) + 2, ny)
        if c0 >= c1 or r0 >= r1:
            return None
        return slice(r0, r1), slice(c0, c1)

    def cell_of(self, xy_m: np.ndarray) -> np.ndarray:
        """Integer ``(row, col)`` of the cells containing world points (..., 2) -> (..., 2)."""
        xy = np.asarray(xy_m, dtype=np.float64)
        col = np.floor((xy[..., 0] - self.origin_m[0]) / self.resolution_m).astype(int)
        row = np.floor((xy[..., 1] - self.origin_m[1]) / self.resolution_m).astype(int)
        return np.stack([row, col], axis=-1)


class Reading(Protocol):
    """A preprocessed sensor reading that can be turned into a log-odds increment."""

    time_s: float

    def increment(
        self, geometry: GridGeometry, rng: np.random.Generator | None = None
    ) -> LogOddsIncrement:
        """The reading's log likelihood ratio over the cells it informs."""
        ...


@dataclass(frozen=True)
class GridConfig:
    """Configuration of a :class:`FireGrid`.

    Attributes:
        prior: initial fire probability of every cell, in (0, 1).
        p_min: lower clamp of cell probabilities, in (0, prior].
        p_max: upper clamp of cell probabilities, in [prior, 1).
        time_tolerance_s: a reading may be stamped up to this much before the grid's clock
            (network latency); it is then applied at the grid's time. Older readings are errors.
        max_gap_s: a reading stamped more than this after the grid's clock is an error (a
            time stamp on another clock, such as epoch seconds on a grid that starts at 0);
            default one week, far beyond any mission.
    """

    prior: float = 0.01
    p_min: float = 1e-4
    p_max: float = 1.0 - 1e-4
    time_tolerance_s: float = 0.5
    max_gap_s: float = 7 * 86400.0

    def __post_init__(self) -> None:
        prior = probability("grid.prior", self.prior, open_interval=True)
        bounds_from_probability(self.p_min, self.p_max)
        if not self.p_min <= prior <= self.p_max:
            raise FusionInputError(
                f"grid.prior: {prior} must lie within [p_min, p_max] = [{self.p_min}, {self.p_max}]"
            )
        positive("grid.time_tolerance_s", self.time_tolerance_s, allow_zero=True)
        positive("grid.max_gap_s", self.max_gap_s)


class _Instant:
    """The readings of one instant on a grid (:meth:`FireGrid._add`): base and running sum.

    ``base`` holds the log-odds from before the instant, ``total`` the sum of its increments
    and ``written`` the clamped value last written, for the cells in ``touched``. A cell whose
    log-odds no longer equals ``written`` was changed from outside and starts afresh. The
    arrays are kept from instant to instant; a new instant clears only the windows the last
    one touched.
    """

    def __init__(self, shape: tuple[int, int]) -> None:
        self.key: float | None = None
        self.base = np.zeros(shape, LOGODDS_DTYPE)
        self.total = np.zeros(shape, np.float64)
        self.written = np.zeros(shape, LOGODDS_DTYPE)
        self.touched = np.zeros(shape, bool)
        self._windows: list[tuple[slice, slice]] = []

    def start(self, key: float) -> None:
        """Begin a new instant (nothing touched yet)."""
        for win in self._windows:
            self.touched[win] = False
        self._windows.clear()
        self.key = key

    def add(
        self,
        logodds: np.ndarray,
        rows: slice,
        cols: slice,
        values: np.ndarray,
        bounds: tuple[float, float],
    ) -> None:
        """Add one increment over a window and write ``clamp(base + total)`` there."""
        cur = logodds[rows, cols]
        base, total = self.base[rows, cols], self.total[rows, cols]
        written, touched = self.written[rows, cols], self.touched[rows, cols]
        fresh = ~touched | (cur != written)
        base[fresh] = cur[fresh]
        total[fresh] = 0.0
        touched[...] = True
        self._windows.append((rows, cols))
        total += values  # float64 sum of finite float32 ratios: no overflow, no NaN
        np.clip(base + total, bounds[0], bounds[1], out=cur, casting="same_kind")  # eq. (6)
        written[...] = cur


@dataclass(eq=False)
class FireGrid:
    """The fire grid: per-cell log-odds, a clock, and the prediction-update cycle.

    Attributes:
        geometry: georeference and terrain.
        config: prior, clamps and time tolerance.
        spread: transition model of eq. (5), or None for a static grid (prediction = identity).
        time_s: the grid's clock, seconds.
        logodds: (ny, nx) float32 cell log-odds.
    """

    geometry: GridGeometry
    config: GridConfig = field(default_factory=GridConfig)
    spread: _transition.SpreadModel | None = None
    time_s: float = 0.0
    logodds: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        self.bounds = bounds_from_probability(self.config.p_min, self.config.p_max)
        if self.logodds is None:
            prior_l = np.float32(logit(self.config.prior))
            self.logodds = np.full(self.geometry.shape, prior_l, dtype=LOGODDS_DTYPE)
        else:
            arr = np.asarray(self.logodds)
            if arr.shape != self.geometry.shape or not np.all(np.isfinite(arr)):
                raise FusionInputError(
                    f"logodds: need finite values of shape {self.geometry.shape}, got {arr.shape}"
                )
            self.logodds = np.clip(arr.astype(LOGODDS_DTYPE), *self.bounds)
        self.time_s = float(finite_array("time_s", self.time_s, ()))
        self._predictor = (
            None if self.spread is None else _transition.Predictor(self.spread, self.geometry)
        )
        self._instant: _Instant | None = None

    # -- state -------------------------------------------------------------------------------
    def probability(self) -> np.ndarray:
        """(ny, nx) float64 fire probability ``p(h_i | S)`` of every cell."""
        return sigmoid(self.logodds.astype(np.float64))

    # -- prediction, eq. (5) -----------------------------------------------------------------
    def predict_to(self, time_s: float) -> None:
        """Run the transition model up to ``time_s`` (eq. 5); ``time_s == time`` is a no-op.

        Raises:
            FusionInputError: when ``time_s`` is non-finite or earlier than the grid's clock.
        """
        t = self._checked_time(time_s)
        if t <= self.time_s:
            return
        if self._predictor is not None:
            self._predictor.predict(self.logodds, t - self.time_s, self.bounds)
        self.time_s = t

    def _checked_time(self, time_s: float) -> float:
        try:
            t = float(time_s)
        except (TypeError, ValueError) as exc:
            raise FusionInputError(f"time_s: not a number ({time_s!r})") from exc
        if not np.isfinite(t):
            raise FusionInputError(f"time_s: non-finite time stamp {time_s!r}")
        if t < self.time_s - self.config.time_tolerance_s:
            raise FusionInputError(
                f"time_s: reading at {t:.3f} s is older than the grid clock {self.time_s:.3f} s "
                f"by more than time_tolerance_s={self.config.time_tolerance_s}"
            )
        if t - self.time_s > self.config.max_gap_s:
            raise FusionInputError(
                f"time_s: reading at {t:.6g} s is {t - self.time_s:.6g} s after the grid clock "
                f"{self.time_s:.6g} s, more than max_gap_s={self.config.max_gap_s:g} (a time "
                "stamp on another clock, e.g. epoch seconds on a grid that starts at 0?)"
            )
        return t

    # -- update, eqs. (2)-(4), (6) -----------------------------------------------------------
    def apply(self, reading: Reading, rng: np.random.Generator | None = None) -> LogOddsIncrement:
        """Predict to the reading's time stamp, then add its log likelihood ratio.

        The increment is computed (and the reading validated) before the grid is touched, so an
        invalid reading leaves the grid exactly as it was. Returns the increment, which can be
        sent to other grids (:meth:`apply_increment`).
        """
        return self.apply_all([reading], rng)[0]

    def apply_all(
        self, readings: Iterable[Reading], rng: np.random.Generator | None = None
    ) -> list[LogOddsIncrement]:
        """Apply several readings: eq. (6) for those taken at one instant, their log-ratios add.

        All readings are validated and converted first, so an invalid one leaves the grid as it
        was. They are then applied in time order, the grid predicting up to each reading's time
        stamp before adding it (readings within the time tolerance of the clock are applied at
        the clock's time). Returns the increments in the order of ``readings``.
        """
        readings = list(readings)
        times = [self._checked_time(r.time_s) for r in readings]
        increments = [r.increment(self.geometry, rng) for r in readings]
        for k in sorted(range(len(readings)), key=times.__getitem__):
            self.predict_to(max(times[k], self.time_s))
            self._add(increments[k])
        return increments

    def apply_increment(self, increment: LogOddsIncrement) -> None:
        """Add an increment produced elsewhere (another vehicle's grid), predicting first."""
        rows, cols = increment.window
        ny, nx = self.geometry.shape
        h, w = increment.values.shape
        if h and w and (rows.start < 0 or cols.start < 0 or rows.stop > ny or cols.stop > nx):
            raise FusionInputError(
                f"increment: window rows {rows.start}:{rows.stop}, cols {cols.start}:{cols.stop} "
                f"outside the grid of shape {self.geometry.shape}"
            )
        finite_array("increment.values", increment.values, (None, None))
        self.predict_to(max(self._checked_time(increment.time_s), self.time_s))
        self._add(increment)

    def _add(self, inc: LogOddsIncrement) -> None:
        """Eq. (6): readings of one instant add their log ratios, and the sum is clamped once.

        An instant is one grid time (no prediction between): the readings stamped then, and
        those that arrive late within the time tolerance and are applied at it. The log-odds
        from before the instant and the instant's running sum are kept for the cells it
        touched, so the clamped result does not depend on the order of its readings:
        ``(+3, -3)`` and ``(-3, +3)`` at the clamp both give the value before them.
        """
        if inc.values.size == 0:
            return
        rows, cols = inc.window
        key = self.time_s
        if self._instant is None:
            self._instant = _Instant(self.geometry.shape)
        if self._instant.key != key:
            self._instant.start(key)
        self._instant.add(self.logodds, rows, cols, inc.values, self.bounds)

    # -- alarms, eq. (16) ----------------------------------------------------------------------
    def alarms(self, threshold: float = 0.5) -> list[AlarmRegion]:
        """Connected regions over ``threshold`` with their eq. (16) statistics.

        The moments are taken over each region's support above the prior
        (:mod:`fusion.alarms`).
        """
        return extract_alarms(
            self.logodds,
            None,
            threshold,
            self.geometry,
            background=min(self.config.prior, 0.5 * threshold),
        )

    # -- persistence -------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> None:
        """Save values, georeference, configuration and clock to a ``.npz`` file, losslessly.

        The file is written to a temporary name and renamed, so an interrupted save never
        leaves a half-written grid behind.
        """
        path = Path(path)
        spread = {} if self.spread is None else self.spread.to_dict()
        payload = {
            "format_version": np.array(_FILE_FORMAT_VERSION),
            "logodds": self.logodds,
            "origin_m": np.array(self.geometry.origin_m),
            "resolution_m": np.array(self.geometry.resolution_m),
            "elevation_m": self.geometry.elevation_m,
            "elevation_sigma_m": np.array(self.geometry.elevation_sigma_m),
            "time_s": np.array(self.time_s),
            "config": np.array(
                [
                    self.config.prior,
                    self.config.p_min,
                    self.config.p_max,
                    self.config.time_tolerance_s,
                    self.config.max_gap_s,
                ]
            ),
            "spread_keys": np.array(sorted(spread), dtype=str),
            "spread_values": np.array([spread[k] for k in sorted(spread)], dtype=np.float64),
        }
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp.npz")
        os.close(fd)
        try:
            np.savez(tmp, **payload)
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)

    @staticmethod
    def load(path: str | os.PathLike[str]) -> FireGrid:
        """Load a grid saved by :meth:`save`.

        Raises:
            GridFileError: naming the file and the missing or inconsistent field.
        """
        path = Path(path)
        try:
            data = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise GridFileError(f"{path}: cannot read grid file ({exc})") from exc
        with data:
            need = [
                "format_version",
                "logodds",
                "origin_m",
                "resolution_m",
                "elevation_m",
                "elevation_sigma_m",
                "time_s",
                "config",
                "spread_keys",
                "spread_values",
            ]
            missing = [k for k in need if k not in data.files]
            if missing:
                raise GridFileError(f"{path}: missing field(s) {missing}")
            if int(data["format_version"]) != _FILE_FORMAT_VERSION:
                raise GridFileError(
                    f"{path}: format_version {int(data['format_version'])} is not supported "
                    f"(expected {_FILE_FORMAT_VERSION})"
                )
            try:
                geometry = GridGeometry(
                    tuple(data["origin_m"]),
                    float(data["resolution_m"]),
                    data["elevation_m"],
                    float(data["elevation_sigma_m"]),
                )
                values = [float(v) for v in np.atleast_1d(data["config"])]
                if len(values) not in (4, 5):  # files before max_gap_s have 4
                    raise GridFileError(f"{path}: config has {len(values)} values, expected 5")
                config = GridConfig(*values)
                keys = [str(k) for k in data["spread_keys"]]
                spread = (
                    _transition.SpreadModel.from_dict(
                        dict(zip(keys, data["spread_values"].tolist(), strict=True))
                    )
                    if keys
                    else None
                )
                logodds = data["logodds"]
                if logodds.dtype != LOGODDS_DTYPE:
                    raise GridFileError(f"{path}: logodds dtype {logodds.dtype}, expected float32")
                grid = FireGrid(geometry, config, spread, float(data["time_s"]), logodds.copy())
            except FusionInputError as exc:
                raise GridFileError(f"{path}: {exc}") from exc
        if not np.array_equal(grid.logodds, logodds):
            raise GridFileError(f"{path}: logodds outside the configured bounds")
        return grid
