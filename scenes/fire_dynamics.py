"""Fire dynamics for the synthetic scenes: flame flicker, stochastic spread, ground truth.

Pure numpy; no MuJoCo (the flame geometry is built elsewhere from this state). Frames: world
ENU metres, times in seconds. Every grid here has the layout of :class:`scenes.terrain.Terrain`
and ``fusion.GridGeometry``: cell ``[r, c]`` covers ``x in [x0 + c res, x0 + (c + 1) res)``,
``y in [y0 + r res, y0 + (r + 1) res)`` with its centre at ``(x0 + (c + 0.5) res,
y0 + (r + 0.5) res)``, row 0 at the south edge. Target grids are taken duck-typed as
``origin_m``, ``resolution_m``, ``shape`` (this module imports nothing from ``fusion``).

* :class:`FlickerProcess`: seeded stationary flame puffing, a resonant AR(2) process whose
  spectrum peaks at the pool-fire puffing frequency ``f = 1.5 / sqrt(D)`` Hz.
* :class:`CellularFireSpread`: seeded stochastic cellular automaton (first-passage spread
  with random ignition delays) driven by fuel, wind (McArthur-like) and slope (McArthur).
* :func:`rasterise_footprint` / :func:`disk_footprint`: exact / supersampled fractions of each
  cell of a target grid covered by burning cells or by a disk (the ground truth).
* :class:`FireState`: centre, burning area and equivalent diameter of a fire at a time.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from scenes._validation import finite, positive
from scenes.terrain import Terrain

# --- flicker -------------------------------------------------------------------------------
_PUFFING_COEFF_HZ_SQRT_M = 1.5  # f = 1.5 D^-1/2 (Hz, D in metres): pool-fire puffing law
_FLICKER_MIN_FACTOR = 0.2  # floor of the multiplicative flicker factors
_FLICKER_MAX_RELATIVE_STD = 0.6  # above this the floor would bias the mean noticeably
_FLICKER_MIN_SAMPLES_PER_PERIOD = 4.0  # puffing period must span >= 4 generator steps
_FLICKER_CHUNK_SAMPLES = 2048  # samples generated per lazy extension (fixed: determinism)

# --- spread --------------------------------------------------------------------------------
_SLOPE_COEFF_PER_DEG = 0.069  # McArthur: ROS doubles for every 10 degrees upslope
_MAX_SLOPE_DEG = 30.0  # slope (up or down) is clipped to the range of the correlation
_DEFAULT_WIND_COEFF_S_M = 0.1  # wind factor exp(c U cos), c in s/m (McArthur Mk5 ~ 0.084)
_DELAY_GAMMA_SHAPE = 9.0  # ignition delay ~ Gamma(9, 1/9) x mean: coefficient of variation 1/3
# First-passage growth takes the fastest of many random paths, so a front of Gamma(9) delays
# with mean d / ROS runs faster than ROS. Measured (flat, no wind, 8 neighbours, fires of
# radius 50-175 cells, 16 seeds): the area-equivalent radius grows at 1.326 x ROS (seed-to-seed
# SD 0.003), hence delays are stretched by this factor so that the front runs at ROS.
_FPP_SPEED_RATIO = 1.326
_NEIGHBOUR_OFFSETS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


class FireDynamicsError(ValueError):
    """An input to the fire dynamics is invalid; the message names the argument and value."""


class GridLike(Protocol):
    """Any grid with the module's cell layout (e.g. ``fusion.GridGeometry``)."""

    @property
    def origin_m(self) -> tuple[float, float]:
        """``(x0, y0)`` south-west corner of cell (0, 0), world ENU metres."""
        ...

    @property
    def resolution_m(self) -> float:
        """Cell side, metres."""
        ...

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``."""
        ...


# =========================================================================== validation


def _finite(name: str, value: float) -> float:
    return finite(name, value, FireDynamicsError)


def _positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    return positive(name, value, FireDynamicsError, allow_zero=allow_zero)


def _xy(name: str, value: object) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise FireDynamicsError(f"{name}: need two finite numbers (x, y) metres, got {value!r}")
    return a


def _shape(name: str, value: object) -> tuple[int, int]:
    try:
        ny, nx = (int(v) for v in value)  # type: ignore[attr-defined]
        ok = (ny, nx) == tuple(value) and ny >= 1 and nx >= 1  # type: ignore[arg-type]
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise FireDynamicsError(f"{name}: need (ny, nx) positive integers, got {value!r}")
    return ny, nx


def _rng(name: str, rng: object) -> np.random.Generator:
    """An own stream seeded once from ``rng``: later use of ``rng`` never changes ours."""
    if not isinstance(rng, np.random.Generator):
        raise FireDynamicsError(f"{name}: need a numpy.random.Generator, got {rng!r}")
    return np.random.default_rng(rng.integers(0, 2**63, size=4))


# =========================================================================== flicker


def puffing_frequency_hz(diameter_m: float) -> float:
    """Puffing (flicker) frequency of a pool fire of diameter ``diameter_m`` metres, Hz.

    The empirical pool-fire correlation ``f = 1.5 / sqrt(D)`` (``D`` in metres; e.g. Cetegen &
    Ahmed 1993, and the Froude scaling ``f ~ sqrt(g / D)`` behind it): 1.5 Hz for ``D = 1 m``.
    """
    d = _positive("diameter_m", diameter_m)
    return _PUFFING_COEFF_HZ_SQRT_M / math.sqrt(d)


class FlickerProcess:
    """Seeded stationary flame flicker peaking at the puffing frequency ``1.5 / sqrt(D)`` Hz.

    The pool-fire puffing correlation ``f = 1.5 D^-1/2`` (Hz, ``D`` metres; 1.5 Hz for a 1 m
    fire) sets the peak. A unit-variance resonant AR(2) process ``z`` is generated on the fixed
    step ``dt_s``::

        z[n] = a1 z[n-1] + a2 z[n-2] + sigma e[n],   a1 = 2 r cos(theta), a2 = -r^2,

    with poles ``r exp(+-i theta)``: ``r = exp(-omega dt / (2 Q))`` (``omega = 2 pi f``,
    quality factor ``Q``, half-power bandwidth ``f / Q``), and ``theta`` chosen so that the
    AR(2) spectrum's maximum lies exactly at ``omega`` (``cos theta = 2 r cos(omega dt) /
    (1 + r^2)``); ``sigma`` makes the stationary variance 1, and the first two samples are drawn
    from the stationary law (no start-up transient). The outputs are lognormal multiplicative
    factors, mean exactly 1 and standard deviation exactly ``relative_std``::

        height = exp(s z_h - s^2 / 2),  s = sqrt(log(1 + relative_std^2)),

    floored at 0.2 (below ``z = -3.2`` for ``relative_std <= 0.6``: the floor is met with
    probability < 1e-3 and shifts the mean by < 1e-4). Brightness uses
    ``z_b = c z_h + sqrt(1 - c^2) w`` with ``w`` an independent copy of the process
    (``c = brightness_correlation``), so it has the same spectrum and moments and is strongly
    but not perfectly correlated with the height (correlation ``(exp(s^2 c) - 1) /
    (exp(s^2) - 1)``, about ``c``).

    Values between steps are interpolated linearly. Samples are generated lazily in fixed
    chunks from a stream seeded once from ``rng`` at construction, so a value depends only on
    the seed and the time, never on the order or number of queries.

    Args:
        diameter_m: fire diameter ``D``, metres (> 0).
        rng: seeds the process (one draw at construction).
        dt_s: generator step, seconds; the puffing period must span >= 4 steps.
        relative_std: standard deviation of the factors, in [0, 0.6].
        quality_factor: ``Q`` of the resonance (>= 1); 4 gives a clear peak (its spectral
            density is about ``Q^2`` times that at 0 Hz).
        brightness_correlation: ``c`` in [0, 1].

    Raises:
        FireDynamicsError: naming the argument and value.
    """

    def __init__(
        self,
        diameter_m: float,
        rng: np.random.Generator,
        *,
        dt_s: float = 1.0 / 60.0,
        relative_std: float = 0.25,
        quality_factor: float = 4.0,
        brightness_correlation: float = 0.9,
    ) -> None:
        self.diameter_m = _positive("flicker.diameter_m", diameter_m)
        self.dt_s = _positive("flicker.dt_s", dt_s)
        self.relative_std = _positive("flicker.relative_std", relative_std, allow_zero=True)
        if self.relative_std > _FLICKER_MAX_RELATIVE_STD:
            raise FireDynamicsError(
                f"flicker.relative_std: must be <= {_FLICKER_MAX_RELATIVE_STD}, "
                f"got {relative_std!r}"
            )
        q = _finite("flicker.quality_factor", quality_factor)
        if q < 1.0:
            raise FireDynamicsError(f"flicker.quality_factor: must be >= 1, got {quality_factor!r}")
        c = _finite("flicker.brightness_correlation", brightness_correlation)
        if not 0.0 <= c <= 1.0:
            raise FireDynamicsError(
                f"flicker.brightness_correlation: must be in [0, 1], got {brightness_correlation!r}"
            )
        self.frequency_hz = puffing_frequency_hz(self.diameter_m)
        if self.frequency_hz * self.dt_s * _FLICKER_MIN_SAMPLES_PER_PERIOD > 1.0:
            raise FireDynamicsError(
                f"flicker.diameter_m: {diameter_m!r} puffs at {self.frequency_hz:.3g} Hz, too "
                f"fast for dt_s={dt_s!r} (need >= {_FLICKER_MIN_SAMPLES_PER_PERIOD:g} steps a "
                "period)"
            )
        self.quality_factor = q
        self.brightness_correlation = c
        w = 2.0 * math.pi * self.frequency_hz * self.dt_s  # peak, radians a step
        r = math.exp(-w / (2.0 * q))
        theta = math.acos(2.0 * r * math.cos(w) / (1.0 + r * r))
        self._a1 = 2.0 * r * math.cos(theta)
        self._a2 = -r * r
        a1, a2 = self._a1, self._a2
        gamma0 = (1.0 - a2) / ((1.0 + a2) * ((1.0 - a2) ** 2 - a1 * a1))  # unit innovations
        self._sigma = 1.0 / math.sqrt(gamma0)
        self._rho1 = a1 / (1.0 - a2)  # lag-1 autocorrelation
        self._s = math.sqrt(math.log1p(self.relative_std**2))
        self._rng = _rng("flicker.rng", rng)
        rho = self._rho1
        z0 = self._rng.standard_normal(2)  # (height, independent) stationary start
        z1 = rho * z0 + math.sqrt(1.0 - rho * rho) * self._rng.standard_normal(2)
        self._state = [(float(z0[0]), float(z1[0])), (float(z0[1]), float(z1[1]))]
        self._height = np.empty(0)
        self._bright = np.empty(0)
        self._latent = np.empty(0)

    def _extend(self, n_samples: int) -> None:
        """Generate fixed chunks until at least ``n_samples`` samples exist."""
        while self._height.size < n_samples:
            e = self._rng.standard_normal((2, _FLICKER_CHUNK_SAMPLES)) * self._sigma
            z = np.empty((2, _FLICKER_CHUNK_SAMPLES))
            a1, a2 = self._a1, self._a2
            for k in range(2):
                zm2, zm1 = self._state[k]
                ek = e[k].tolist()
                out = [0.0] * _FLICKER_CHUNK_SAMPLES
                for i in range(_FLICKER_CHUNK_SAMPLES):
                    zm2, zm1 = zm1, a1 * zm1 + a2 * zm2 + ek[i]
                    out[i] = zm1
                self._state[k] = (zm2, zm1)
                z[k] = out
            c = self.brightness_correlation
            zb = c * z[0] + math.sqrt(1.0 - c * c) * z[1]
            s = self._s
            h = np.maximum(np.exp(s * z[0] - 0.5 * s * s), _FLICKER_MIN_FACTOR)
            b = np.maximum(np.exp(s * zb - 0.5 * s * s), _FLICKER_MIN_FACTOR)
            self._height = np.concatenate([self._height, h])
            self._bright = np.concatenate([self._bright, b])
            self._latent = np.concatenate([self._latent, z[0]])

    def values(
        self,
        times_s: np.ndarray,
        *,
        output: Literal["height", "brightness", "latent"] = "height",
    ) -> np.ndarray:
        """Flicker factors at times ``times_s`` (any shape, seconds >= 0) -> same shape float64.

        ``output`` picks the flame-height factor, the brightness factor (class docstring), or
        ``"latent"``: the unit-variance Gaussian resonant process ``z_h`` behind the height
        (for models that need the puffing as a Gaussian, :mod:`scenes.flame_field`).
        """
        t = np.asarray(times_s, dtype=np.float64)
        if not np.all(np.isfinite(t)) or (t.size and float(t.min()) < 0.0):
            raise FireDynamicsError(f"flicker.times_s: need finite times >= 0, got {times_s!r}")
        if output not in ("height", "brightness", "latent"):
            raise FireDynamicsError(
                f"flicker.output: must be 'height', 'brightness' or 'latent', got {output!r}"
            )
        u = t / self.dt_s
        i0 = np.floor(u).astype(np.int64)
        self._extend(int(i0.max(initial=0)) + 2)
        series = {"height": self._height, "brightness": self._bright, "latent": self._latent}[
            output
        ]
        frac = u - i0
        return series[i0] * (1.0 - frac) + series[i0 + 1] * frac

    def value(self, time_s: float, *, output: Literal["height", "brightness"] = "height") -> float:
        """Flicker factor at one time (seconds >= 0): see :meth:`values`."""
        return float(self.values(np.asarray(time_s, dtype=np.float64), output=output))

    def brightness(self, time_s: float) -> float:
        """Brightness factor at one time (seconds >= 0)."""
        return self.value(time_s, output="brightness")


# =========================================================================== footprints


def _overlap_1d(
    src_lo: float, src_res: float, n_src: int, tgt_lo: float, tgt_res: float, n_tgt: int
) -> tuple[np.ndarray, int, int]:
    """Overlap lengths of two 1D cell partitions, restricted to the target cells that meet.

    Returns:
        ``(O, j0, j1)``: (j1 - j0, n_src) float64 overlap lengths, metres, of target cells
        ``j0 .. j1 - 1`` with source cells ``0 .. n_src - 1`` starting at ``src_lo``.
    """
    src_hi = src_lo + n_src * src_res
    j0 = max(math.floor((src_lo - tgt_lo) / tgt_res), 0)
    j1 = min(math.ceil((src_hi - tgt_lo) / tgt_res), n_tgt)
    if j1 <= j0:
        return np.zeros((0, n_src)), 0, 0
    t_edges = tgt_lo + tgt_res * np.arange(j0, j1 + 1)
    s_edges = src_lo + src_res * np.arange(n_src + 1)
    lo = np.maximum(t_edges[:-1, None], s_edges[None, :-1])
    hi = np.minimum(t_edges[1:, None], s_edges[None, 1:])
    return np.maximum(hi - lo, 0.0), j0, j1


def rasterise_footprint(
    burning_mask_or_cells: np.ndarray,
    source_origin_m: tuple[float, float],
    source_resolution_m: float,
    target_origin_m: tuple[float, float],
    target_resolution_m: float,
    target_shape: tuple[int, int],
) -> np.ndarray:
    """Fraction of each target cell covered by burning source cells (exact area overlap).

    Both grids are axis-aligned with the module's layout. The overlap of source cell ``(a, b)``
    with target cell ``(i, j)`` is ``oy[i, a] * ox[j, b]`` (separable), so the covered area is
    ``Oy @ M @ Ox.T`` on the bounding box of the burning cells and the target cells it meets:
    two small dense products (about 5 ms for 400 x 400 onto 400 x 400 on 2 cores). The burnt
    area is conserved exactly (to rounding) wherever the target grid covers it; parts outside
    the target grid are dropped.

    Args:
        burning_mask_or_cells: either a (ny_s, nx_s) mask on the source grid, bool or float
            coverage weights in [0, 1]; or an (n, 2) *integer* array of ``(row, col)`` indices
            of burning source cells (duplicates count once; rows/cols may be any integers).
        source_origin_m: ``(x0, y0)`` of the source grid, world ENU metres.
        source_resolution_m: source cell side, metres.
        target_origin_m: ``(x0, y0)`` of the target grid, world ENU metres.
        target_resolution_m: target cell side, metres.
        target_shape: ``(ny, nx)`` of the target grid.

    Returns:
        (ny, nx) float32 fractions in [0, 1].

    Raises:
        FireDynamicsError: naming the argument and value.
    """
    s_org = _xy("rasterise.source_origin_m", source_origin_m)
    s_res = _positive("rasterise.source_resolution_m", source_resolution_m)
    t_org = _xy("rasterise.target_origin_m", target_origin_m)
    t_res = _positive("rasterise.target_resolution_m", target_resolution_m)
    ny, nx = _shape("rasterise.target_shape", target_shape)
    out = np.zeros((ny, nx), np.float32)
    a = np.asarray(burning_mask_or_cells)
    if a.ndim == 2 and a.shape[1] == 2 and np.issubdtype(a.dtype, np.integer):
        if a.shape[0] == 0:
            return out
        r0, c0 = a.min(axis=0)
        r1, c1 = a.max(axis=0) + 1
        weights = np.zeros((int(r1 - r0), int(c1 - c0)))
        weights[a[:, 0] - r0, a[:, 1] - c0] = 1.0
    elif a.ndim == 2 and (a.dtype == np.bool_ or np.issubdtype(a.dtype, np.floating)):
        w = a.astype(np.float64)
        if not np.all(np.isfinite(w)) or (w.size and (w.min() < 0.0 or w.max() > 1.0)):
            raise FireDynamicsError(
                "rasterise.burning_mask_or_cells: mask weights must be finite and in [0, 1]"
            )
        rows = np.flatnonzero(w.any(axis=1))
        cols = np.flatnonzero(w.any(axis=0))
        if rows.size == 0:
            return out
        r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
        weights = w[r0:r1, c0:c1]
    else:
        raise FireDynamicsError(
            "rasterise.burning_mask_or_cells: need a 2D bool/float mask or an (n, 2) integer "
            f"array of (row, col); got dtype {a.dtype} shape {a.shape}"
        )
    ox, j0, j1 = _overlap_1d(s_org[0] + c0 * s_res, s_res, weights.shape[1], t_org[0], t_res, nx)
    oy, i0, i1 = _overlap_1d(s_org[1] + r0 * s_res, s_res, weights.shape[0], t_org[1], t_res, ny)
    if j1 > j0 and i1 > i0:
        covered = (oy @ weights @ ox.T) / (t_res * t_res)
        out[i0:i1, j0:j1] = np.clip(covered, 0.0, 1.0)
    return out


def disk_footprint(
    centre_xy_m: tuple[float, float],
    diameter_m: float,
    target_origin_m: tuple[float, float],
    target_resolution_m: float,
    target_shape: tuple[int, int],
    supersample: int = 8,
) -> np.ndarray:
    """Fraction of each target cell covered by a disk, by ``supersample^2`` points a cell.

    Only the cells of the disk's bounding window are sampled. Each cell's fraction is the share
    of its ``supersample x supersample`` sub-cell centres inside the disk; the disk's total
    area is then within ``h (4 D + 8 h)`` of ``pi D^2 / 4`` (``h = res / supersample``: the
    error is bounded by the area of the sub-cells the circle crosses, at most ``4 (D / h + 2)``
    of them for a convex curve of width ``D``), usually far closer since errors cancel.

    Args:
        centre_xy_m: disk centre ``(x, y)``, world ENU metres.
        diameter_m: disk diameter, metres (>= 0).
        target_origin_m: ``(x0, y0)`` of the target grid, world ENU metres.
        target_resolution_m: target cell side, metres.
        target_shape: ``(ny, nx)`` of the target grid.
        supersample: sub-samples per cell side (>= 1).

    Returns:
        (ny, nx) float32 fractions in [0, 1] (parts of the disk off the grid are dropped).

    Raises:
        FireDynamicsError: naming the argument and value.
    """
    cx, cy = _xy("disk.centre_xy_m", centre_xy_m)
    d = _positive("disk.diameter_m", diameter_m, allow_zero=True)
    t_org = _xy("disk.target_origin_m", target_origin_m)
    res = _positive("disk.target_resolution_m", target_resolution_m)
    ny, nx = _shape("disk.target_shape", target_shape)
    if isinstance(supersample, bool) or not isinstance(supersample, int | np.integer):
        raise FireDynamicsError(f"disk.supersample: need an integer >= 1, got {supersample!r}")
    s = int(supersample)
    if s < 1:
        raise FireDynamicsError(f"disk.supersample: need an integer >= 1, got {supersample!r}")
    out = np.zeros((ny, nx), np.float32)
    radius = 0.5 * d
    j0 = max(math.floor((cx - radius - t_org[0]) / res), 0)
    j1 = min(math.floor((cx + radius - t_org[0]) / res) + 1, nx)
    i0 = max(math.floor((cy - radius - t_org[1]) / res), 0)
    i1 = min(math.floor((cy + radius - t_org[1]) / res) + 1, ny)
    if d == 0.0 or j1 <= j0 or i1 <= i0:
        return out
    sub = (np.arange(s) + 0.5) / s
    xs = t_org[0] + res * (np.arange(j0, j1)[:, None] + sub[None, :]).ravel()
    ys = t_org[1] + res * (np.arange(i0, i1)[:, None] + sub[None, :]).ravel()
    inside = (ys[:, None] - cy) ** 2 + (xs[None, :] - cx) ** 2 <= radius * radius
    frac = inside.reshape(i1 - i0, s, j1 - j0, s).sum(axis=(1, 3)) / float(s * s)
    out[i0:i1, j0:j1] = frac
    return out


# =========================================================================== fire state


@dataclass(frozen=True, eq=False)
class FireState:
    """Summary of a fire at one time.

    Attributes:
        time_s: the time, seconds.
        centre_xy_m: (2,) float64 area-weighted centroid of the burning cells, world ENU
            metres; NaN when nothing burns.
        burning_area_m2: area of the burning cells, square metres.
        equivalent_diameter_m: ``sqrt(4 A / pi)`` of the burning area ``A``, metres (sets the
            flicker frequency and the flame size).
        burnt_area_m2: area ever ignited by then (burning or burnt out), square metres.
        n_burning: number of burning cells.
    """

    time_s: float
    centre_xy_m: np.ndarray
    burning_area_m2: float
    equivalent_diameter_m: float
    burnt_area_m2: float
    n_burning: int

    @staticmethod
    def from_mask(
        burning_mask: np.ndarray,
        origin_m: tuple[float, float],
        resolution_m: float,
        time_s: float = 0.0,
        ignited_mask: np.ndarray | None = None,
    ) -> FireState:
        """State of a (ny, nx) burning mask (bool, or float coverage in [0, 1]) on a grid.

        ``ignited_mask`` (same shape) gives :attr:`burnt_area_m2`; by default the burning mask.
        """
        org = _xy("fire_state.origin_m", origin_m)
        res = _positive("fire_state.resolution_m", resolution_m)
        w = np.asarray(burning_mask, dtype=np.float64)
        if w.ndim != 2 or not np.all(np.isfinite(w)) or (w.size and w.min() < 0.0):
            raise FireDynamicsError(
                f"fire_state.burning_mask: need a 2D mask of weights >= 0, got shape {w.shape}"
            )
        ign = w if ignited_mask is None else np.asarray(ignited_mask, dtype=np.float64)
        if ign.shape != w.shape:
            raise FireDynamicsError(
                f"fire_state.ignited_mask: shape {ign.shape} differs from the burning mask's "
                f"{w.shape}"
            )
        cell_area = res * res
        total = float(w.sum())
        area = total * cell_area
        if total > 0.0:
            wy, wx = w.sum(axis=1), w.sum(axis=0)
            cx = org[0] + res * (float(wx @ (np.arange(w.shape[1]) + 0.5)) / total)
            cy = org[1] + res * (float(wy @ (np.arange(w.shape[0]) + 0.5)) / total)
            centre = np.array([cx, cy])
        else:
            centre = np.full(2, np.nan)
        centre.setflags(write=False)
        return FireState(
            time_s=_finite("fire_state.time_s", time_s),
            centre_xy_m=centre,
            burning_area_m2=area,
            equivalent_diameter_m=math.sqrt(4.0 * area / math.pi),
            burnt_area_m2=float(ign.sum()) * cell_area,
            n_burning=int(np.count_nonzero(w)),
        )


# =========================================================================== spread


def _cell_residence(fuel: np.ndarray, residence_s: float) -> np.ndarray:
    """Each cell's burning time, seconds (:class:`CellularFireSpread`).

    ``residence_s / f``, ``f`` the slowest flammable fuel factor among the cell and its 8
    neighbours, capped at 1.
    """
    ny, nx = fuel.shape
    pad = np.full((ny + 2, nx + 2), np.inf)
    pad[1:-1, 1:-1] = np.where(fuel > 0.0, fuel, np.inf)
    slowest = np.full((ny, nx), np.inf)
    for dr in (0, 1, 2):
        for dc in (0, 1, 2):
            slowest = np.minimum(slowest, pad[dr : dr + ny, dc : dc + nx])
    return residence_s / np.minimum(slowest, 1.0)  # no flammable cell about it: residence_s


class CellularFireSpread:
    """Seeded stochastic cellular fire spread on its own square grid over a terrain.

    Grid: cells of ``cell_m`` from the terrain's south-west corner over its full extent
    (``shape = floor(extent / cell_m)``), module layout; cell elevations are the terrain's
    bilinear elevation at the cell centres.

    Rate of spread from a cell to each of its 8 neighbours, metres per second::

        ROS = base_rate_m_s * fuel(target) * exp(c_w (wind . u)) * exp(0.069 slope_deg)

    ``u`` the unit direction to the neighbour (so ``wind . u = U cos(angle)``), ``c_w`` =
    ``wind_coefficient_s_m`` (default 0.1 s/m: McArthur's Mk5 forest meter has
    ``exp(0.0234 V)``, V in km/h, i.e. ``exp(0.084 U)`` with U in m/s, rounded up; pass your
    own for a steeper response), ``slope_deg`` the terrain slope along ``u`` (positive upslope,
    McArthur: doubling per 10 degrees; the same expression halves the rate per 10 degrees
    downslope), clipped to +-30 degrees. Distances are horizontal.

    Spread is first-passage growth with random ignition delays: when cell ``i`` ignites at
    ``t_i``, neighbour ``j`` (distance ``d_ij``, flammable, not yet ignited) ignites at
    ``t_i + tau_ij`` unless another neighbour ignites it first, provided ``tau_ij`` is under
    ``i``'s burning time (it must catch while ``i`` burns; below).
    ``tau_ij = k d_ij / ROS_ij * G_ij``, ``G_ij ~ Gamma(9, 1/9)`` (mean 1, coefficient of
    variation 1/3) drawn once per link at construction, and ``k = 1.326`` compensates the
    speed-up of first-passage growth (the fastest of many random paths wins), so that on
    flat uniform fuel without wind the burnt area's equivalent radius grows at
    ``base_rate_m_s`` (the 8-neighbour lattice leaves the diagonals about 3.5 % ahead of the
    axes).

    The front needs ``residence_s`` of at least ``1.5 d / ROS`` (flame depth ``ROS residence``
    of 1.5 cells): measured, the front runs at 0.96 ``ROS`` there, 0.78 at ``1.25 d / ROS``,
    and dies out at ``1 d / ROS``; choose ``cell_m <= base_rate_m_s * residence_s / 1.5``.

    Slower fuels burn longer per cell (:attr:`cell_residence_s`): a cell burns ``residence_s
    / f``, ``f`` the slowest flammable fuel factor among itself and its 8 neighbours, capped
    at 1 (a cell whose neighbourhood is all of factor >= 1 keeps ``residence_s``). A link
    runs at its target's rate and must catch while its source burns, so the source has to
    burn as long as its slowest neighbour needs: then the flaming band keeps the reference
    fuel's depth ``base_rate_m_s * residence_s`` in every fuel, a grass front goes on into
    litter, and the criterion above holds wherever it holds for ``f = 1``. Why the lattice
    needs it: a real front is far thinner than a cell (timber litter, Anderson's fuel model
    8: about 0.5 m/min (Anderson 1982, INT-GTR-122) with a flame residence of ``384 /
    sigma`` min, about 12 s at ``sigma`` = 2000 ft^-1 (Anderson 1969, INT-RP-69): a band of
    about 0.1 m), while the lattice propagates only a band of at least 1.5 cells, so it has
    to hold each cell for the time a slower front takes to cross that band. With one
    ``residence_s`` for all fuels, forest-floor litter (``f`` = 0.3 of 0.03 m/s: ``1.5 d /
    ROS`` = 167 s against 60 s) put out every fire lit in it within two minutes, and a grass
    front all but stopped at its edge: a numerical extinction, not a physical one (litter
    fires creep on). What the lattice overstates: the band is deeper than the real one (in
    every fuel, and most in the slow ones), hence the burning area and, at a fixed heat
    release per area, the heat release, the flame height and the UV of a litter or shrub
    front (per metre of front a litter fire burns as a grass fire does, where Byram's
    intensity ``I = H w R`` scales with its rate of spread).
    (The memoryless rule, igniting with probability ``1 - exp(-ROS dt / d)`` each step, was
    measured to run 4.5 x faster than ``ROS`` and, once rescaled, to need ``residence_s >= 4 d
    / ROS``: 0.86 ``ROS`` at ``2 d / ROS``, extinction at ``1 d / ROS``.)

    Ignition times are exact (no time step): :meth:`advance_to` settles every ignition up to
    the given time by label-correcting shortest paths, processed in buckets of
    ``internal_step_s`` (performance only: results are bit-identical whatever the bucket
    width, however the time is split across calls, and in whatever order ignitions are added).
    Queries at a time later than :attr:`time_s` advance to it first. Memory: 8 link delays,
    64 bytes, a cell.

    Non-flammable cells (fuel 0) never ignite; a break of them stops the fire when it is at
    least one cell thick along rows or columns, two cells on a diagonal (diagonal links pass
    between two diagonal neighbours).

    Attributes:
        origin_m: ``(x0, y0)`` south-west corner of cell (0, 0), world ENU metres.
        resolution_m: cell side (``cell_m``), metres.
        shape: ``(ny, nx)``.
        elevation_m: (ny, nx) float64 terrain elevation at the cell centres, metres.
        fuel_factor: (ny, nx) float64 relative fuel.
        cell_residence_s: (ny, nx) float64 how long each cell burns once ignited, seconds.
        time_s: the time up to which the ignitions are settled, seconds (starts at 0).

    Args:
        terrain: the elevations (anything with ``origin_m``, ``resolution_m``, ``shape`` and
            ``elevation_at`` like :class:`scenes.terrain.Terrain`).
        rng: seeds the ignition delays (one draw at construction).
        cell_m: cell side, metres (> 0; at most the terrain's extent).
        fuel_factor: relative fuel (>= 0; 0 = non-flammable: rock, road, water), either a
            (ny, nx) array on this grid or a callable ``f(xy_m)`` taking (ny, nx, 2) cell
            centres (world metres) and returning (ny, nx); default 1 everywhere.
        wind_m_s: (2,) wind (towards which it blows) east and north, metres per second.
        base_rate_m_s: ROS on flat ground, no wind, fuel factor 1, metres per second (> 0;
            0.02-0.05 for grass).
        residence_s: how long a cell amid fuel of factor >= 1 burns, seconds (> 0); slower
            fuel about a cell lengthens it (above).
        wind_coefficient_s_m: ``c_w``, seconds per metre (>= 0).
        internal_step_s: bucket width of the solver, seconds (> 0); default half the shortest
            mean link delay.

    Raises:
        FireDynamicsError: naming the argument and value.
    """

    def __init__(
        self,
        terrain: Terrain,
        rng: np.random.Generator,
        *,
        cell_m: float = 1.0,
        fuel_factor: np.ndarray | Callable[[np.ndarray], np.ndarray] | None = None,
        wind_m_s: tuple[float, float] = (0.0, 0.0),
        base_rate_m_s: float = 0.03,
        residence_s: float = 60.0,
        wind_coefficient_s_m: float = _DEFAULT_WIND_COEFF_S_M,
        internal_step_s: float | None = None,
    ) -> None:
        self.resolution_m = _positive("spread.cell_m", cell_m)
        self.base_rate_m_s = _positive("spread.base_rate_m_s", base_rate_m_s)
        self.residence_s = _positive("spread.residence_s", residence_s)
        self.wind_coefficient_s_m = _positive(
            "spread.wind_coefficient_s_m", wind_coefficient_s_m, allow_zero=True
        )
        self.wind_m_s = _xy("spread.wind_m_s", wind_m_s)
        self.wind_m_s.setflags(write=False)
        try:
            t_origin = (float(terrain.origin_m[0]), float(terrain.origin_m[1]))
            t_res = float(terrain.resolution_m)
            t_ny, t_nx = terrain.shape
        except (AttributeError, TypeError, IndexError, ValueError) as exc:
            raise FireDynamicsError(
                f"spread.terrain: need a Terrain (origin_m, resolution_m, shape), got {terrain!r}"
            ) from exc
        ny = math.floor(t_ny * t_res / self.resolution_m + 1e-9)
        nx = math.floor(t_nx * t_res / self.resolution_m + 1e-9)
        if ny < 1 or nx < 1:
            raise FireDynamicsError(
                f"spread.cell_m: {cell_m!r} exceeds the terrain's extent "
                f"({t_nx * t_res:g} x {t_ny * t_res:g} m)"
            )
        self.origin_m = t_origin
        self.shape = (ny, nx)
        res = self.resolution_m
        xs = t_origin[0] + (np.arange(nx) + 0.5) * res
        ys = t_origin[1] + (np.arange(ny) + 0.5) * res
        centres = np.stack(np.meshgrid(xs, ys), axis=-1)  # (ny, nx, 2)
        elevation = np.asarray(terrain.elevation_at(centres), dtype=np.float64)
        fuel = self._fuel(fuel_factor, centres)
        self.elevation_m = elevation
        self.fuel_factor = fuel
        for a in (centres, elevation, fuel):
            a.setflags(write=False)
        self._centres = centres
        stay = _cell_residence(fuel, self.residence_s)
        stay.setflags(write=False)
        self.cell_residence_s = stay

        rng_own = _rng("spread.rng", rng)
        gamma = rng_own.gamma(_DELAY_GAMMA_SHAPE, 1.0 / _DELAY_GAMMA_SHAPE, (8, ny, nx))
        self._tau = np.full((8, ny, nx), np.inf)  # delay of the link source -> neighbour k
        fastest = np.inf
        for k, (dr, dc) in enumerate(_NEIGHBOUR_OFFSETS):
            src = (slice(max(-dr, 0), ny - max(dr, 0)), slice(max(-dc, 0), nx - max(dc, 0)))
            tgt = (slice(max(dr, 0), ny - max(-dr, 0)), slice(max(dc, 0), nx - max(-dc, 0)))
            dist = res * math.hypot(dr, dc)
            unit = np.array([dc, dr], dtype=np.float64) / math.hypot(dr, dc)
            wind = math.exp(self.wind_coefficient_s_m * float(self.wind_m_s @ unit))
            slope = np.degrees(np.arctan((elevation[tgt] - elevation[src]) / dist))
            slope = np.clip(slope, -_MAX_SLOPE_DEG, _MAX_SLOPE_DEG)
            ros = self.base_rate_m_s * fuel[tgt] * wind * np.exp(_SLOPE_COEFF_PER_DEG * slope)
            with np.errstate(divide="ignore"):
                mean_delay = np.where(ros > 0.0, _FPP_SPEED_RATIO * dist / ros, np.inf)
            if mean_delay.size:
                fastest = min(fastest, float(mean_delay.min()))
            tau = mean_delay * gamma[k][src]
            self._tau[k][src] = np.where(tau < stay[src], tau, np.inf)  # caught while burning
        if internal_step_s is None:
            self.internal_step_s = 0.5 * fastest if math.isfinite(fastest) else 1.0
        else:
            self.internal_step_s = _positive("spread.internal_step_s", internal_step_s)
        self._ign = np.full((ny, nx), np.inf)
        self._dirty = np.zeros((ny, nx), bool)
        self._next_due = np.inf  # earliest ignition time among the changed cells
        self.time_s = 0.0

    def _fuel(self, fuel_factor: object, centres: np.ndarray) -> np.ndarray:
        ny, nx = self.shape
        if fuel_factor is None:
            return np.ones((ny, nx))
        if callable(fuel_factor):
            try:
                values = fuel_factor(centres)
            except Exception as exc:
                raise FireDynamicsError(
                    f"spread.fuel_factor: the callable failed on (ny, nx, 2) = {centres.shape} "
                    f"cell centres: {exc}"
                ) from exc
            name = "spread.fuel_factor(xy_m)"
        else:
            values, name = fuel_factor, "spread.fuel_factor"
        try:
            fuel = np.array(values, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise FireDynamicsError(f"{name}: need a numeric (ny, nx) array: {exc}") from exc
        if fuel.shape != (ny, nx):
            raise FireDynamicsError(
                f"{name}: need shape {(ny, nx)} (the spread grid), got {fuel.shape}"
            )
        if not np.all(np.isfinite(fuel)) or float(fuel.min()) < 0.0:
            raise FireDynamicsError(f"{name}: values must be finite and >= 0")
        return fuel

    # ----------------------------------------------------------------------- ignition

    def ignite(self, xy_m: tuple[float, float], radius_m: float, time_s: float) -> int:
        """Ignite, at ``time_s``, every flammable cell whose centre lies within the disk.

        A disk holding no cell centre (``radius_m`` under half a cell) ignites the cell
        containing ``xy_m``. Cells already ignited keep the earlier time. Ignitions may come
        in any order, also before :attr:`time_s` (the spread is recomputed exactly).

        Args:
            xy_m: disk centre, world ENU metres; must lie on the grid.
            radius_m: disk radius, metres (>= 0).
            time_s: ignition time, seconds.

        Returns:
            The number of cells ignited by this call.

        Raises:
            FireDynamicsError: for a centre off the grid or a disk with no flammable cell.
        """
        xy = _xy("ignite.xy_m", xy_m)
        radius = _positive("ignite.radius_m", radius_m, allow_zero=True)
        t = _finite("ignite.time_s", time_s)
        ny, nx = self.shape
        res = self.resolution_m
        fc = (xy[0] - self.origin_m[0]) / res
        fr = (xy[1] - self.origin_m[1]) / res
        if not (0.0 <= fc < nx and 0.0 <= fr < ny):
            x1, y1 = self.origin_m[0] + nx * res, self.origin_m[1] + ny * res
            raise FireDynamicsError(
                f"ignite.xy_m: {tuple(xy.tolist())} is off the spread grid "
                f"x [{self.origin_m[0]:g}, {x1:g}), y [{self.origin_m[1]:g}, {y1:g})"
            )
        d2 = np.sum((self._centres - xy) ** 2, axis=-1)
        disk = d2 <= radius * radius
        if not disk.any():
            disk[int(fr), int(fc)] = True
        cells = disk & (self.fuel_factor > 0.0)
        if not cells.any():
            raise FireDynamicsError(
                f"ignite.xy_m: no flammable cell within {radius:g} m of {tuple(xy.tolist())}"
            )
        newer = cells & (t < self._ign)
        self._ign[newer] = t
        self._dirty |= newer
        if newer.any():
            self._next_due = min(self._next_due, t)
        self._settle(self.time_s)  # keep every time up to time_s exact
        return int(np.count_nonzero(newer))

    # ----------------------------------------------------------------------- time

    def advance_to(self, time_s: float) -> None:
        """Settle every ignition up to ``time_s`` (seconds); earlier times are a no-op."""
        t_end = _finite("advance_to.time_s", time_s)
        self._settle(t_end)
        self.time_s = max(self.time_s, t_end)

    def step(self, dt_s: float) -> None:
        """Advance by ``dt_s`` seconds (>= 0)."""
        self.advance_to(self.time_s + _positive("step.dt_s", dt_s, allow_zero=True))

    def _settle(self, t_end: float) -> None:
        """Relax the links out of every changed cell ignited by ``t_end`` until none is left.

        Label-correcting shortest paths in time buckets: once no changed cell at or before
        ``t_end`` is left, the ignition times up to ``t_end`` are exact.
        """
        if t_end < self._next_due:
            return
        nx = self.shape[1]
        ign = self._ign.reshape(-1)
        dirty = self._dirty.reshape(-1)
        taus = self._tau.reshape(8, -1)
        steps = [dr * nx + dc for dr, dc in _NEIGHBOUR_OFFSETS]
        while True:
            idx = np.flatnonzero(dirty)
            t_src = ign[idx]
            due = t_src <= t_end
            if not due.any():
                self._next_due = float(t_src.min()) if t_src.size else np.inf
                return
            bucket = min(float(t_src[due].min()) + self.internal_step_s, t_end)
            take = t_src <= bucket
            idx, t_src = idx[take], t_src[take]
            dirty[idx] = False
            for k in range(8):
                cand = t_src + taus[k, idx]
                ok = cand < np.inf
                tgt = idx[ok] + steps[k]  # links off the grid have tau = inf
                cand = cand[ok]
                better = cand < ign[tgt]
                tgt = tgt[better]
                ign[tgt] = cand[better]
                dirty[tgt] = True

    def _at(self, time_s: float, name: str) -> float:
        t = _finite(name, time_s)
        if t > self.time_s:
            self.advance_to(t)
        return t

    # ----------------------------------------------------------------------- state

    @property
    def ignition_time_s(self) -> np.ndarray:
        """(ny, nx) float64 ignition times up to :attr:`time_s`, seconds (inf: not by then)."""
        out = np.where(self._ign <= self.time_s, self._ign, np.inf)
        out.setflags(write=False)
        return out

    def ignited(self, time_s: float) -> np.ndarray:
        """(ny, nx) bool: cells ignited at or before ``time_s`` (burning or burnt out)."""
        t = self._at(time_s, "ignited.time_s")
        return self._ign <= t

    def burning(self, time_s: float) -> np.ndarray:
        """(ny, nx) bool: cells burning at ``time_s`` (ignited, within their residence)."""
        t = self._at(time_s, "burning.time_s")
        return (self._ign <= t) & (t < self._ign + self.cell_residence_s)

    def burnt(self, time_s: float) -> np.ndarray:
        """(ny, nx) bool: cells burnt out by ``time_s``."""
        t = self._at(time_s, "burnt.time_s")
        return self._ign + self.cell_residence_s <= t

    def burning_cells_xy(self, time_s: float) -> np.ndarray:
        """(n, 2) float64 world ENU centres (metres) of the cells burning at ``time_s``."""
        return self._centres[self.burning(time_s)]

    def state(self, time_s: float) -> FireState:
        """:class:`FireState` (centre, burning area, equivalent diameter) at ``time_s``."""
        burning = self.burning(time_s)
        return FireState.from_mask(
            burning, self.origin_m, self.resolution_m, time_s, self._ign <= time_s
        )

    def footprint(self, time_s: float, grid: GridLike) -> np.ndarray:
        """(ny, nx) float32 fraction of each cell of ``grid`` burning at ``time_s``.

        ``grid`` is duck-typed: ``origin_m``, ``resolution_m``, ``shape`` (e.g.
        ``fusion.GridGeometry``); see :func:`rasterise_footprint`.
        """
        try:
            origin, res, shape = grid.origin_m, grid.resolution_m, grid.shape
        except AttributeError as exc:
            raise FireDynamicsError(
                f"footprint.grid: need origin_m, resolution_m and shape, got {grid!r}"
            ) from exc
        return rasterise_footprint(
            self.burning(time_s), self.origin_m, self.resolution_m, origin, res, shape
        )
