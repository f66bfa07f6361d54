"""Reference flight trajectories and wind turbulence for the simulated helicopters (pure numpy).

Frames and conventions:

* World frame: east-north-up (ENU), metres, as everywhere in firebench.
* ``yaw_rad`` is the heading of the body's forward (``+x``) axis, counter-clockwise from world
  east about world up, wrapped to ``[-pi, pi)``; the body-to-world rotation of a level vehicle
  is ``Rz(yaw)`` (``fusion.rotation_from_euler_zyx(yaw, 0, 0)``). ``yaw_rate_rad_s`` is its
  time derivative (of the unwrapped angle).
* A :class:`Trajectory` gives, at any time, position (m), velocity (m/s), acceleration (m/s^2)
  and yaw consistently: velocity and acceleration are the exact time derivatives of the
  position (piecewise analytic). Before ``t = 0`` it holds the start, after ``duration_s`` it
  hovers at the end (zero velocity and acceleration).

Trajectories built here (:func:`waypoint_trajectory`, :func:`lawnmower`, :func:`orbit`) follow
a horizontal path of straight lines and circular arcs parametrised by the horizontal arc
length ``s``. ``speed_m_s`` is the horizontal (ground) speed. The speed profile starts and ends
at rest and is planned so that the horizontal acceleration never exceeds ``max_accel_m_s2``:

* corners get circular fillets of radius ``speed^2 / max_accel`` (each fillet may use at most
  half of each adjacent leg; a clipped fillet of radius ``r`` is flown at ``sqrt(max_accel r)``);
* the speed changes only at a constant tangential acceleration ``a_t`` with
  ``a_t^2 + (v^2 / r)^2 <= max_accel^2`` (full ``max_accel`` on straight legs), planned with a
  backward and a forward pass over the segment ends (rest at both ends of the path).

Position and velocity are continuous; the acceleration is bounded and piecewise continuous,
with steps where a leg meets a fillet or a ramp starts (the tilt a tracking controller asks for
changes there; circular fillets have no curvature ramp).

The height ``z(s)`` is a uniform cubic B-spline in ``s`` (twice continuously differentiable;
knot spacing ``smooth_agl_m / 4``, so each control point acts over ``smooth_agl_m`` of path),
and the vertical velocity and acceleration are its exact derivatives along the flight:
``vz = z'(s) v``, ``az = z''(s) v^2 + z'(s) a_t``. In ``"agl"`` mode the control points are the
terrain elevation along the path, filtered over the control point's window, plus the altitude:

* ``agl_smoothing="envelope"`` (default) takes the *highest* terrain within the 4 knot
  spacings each control point acts on (sampled every 1/8 DEM cell or closer, plus a local
  gradient bound times half the sampling step), so the vehicle is never below ``altitude_m``
  above the (bilinear) terrain it overflies, and is higher over rough ground (MuJoCo's
  triangulated heightfield departs from the bilinear DEM by up to
  ``Terrain.triangulation_error_bound_m``);
* ``"mean"`` takes the local mean, so the height above ground averages ``altitude_m`` but dips
  below it over bumps.

Without a terrain, the ground is the plane ``z = 0`` (AGL equals absolute). The vertical
acceleration comes on top of the horizontal bound: it is set by the terrain, ``smooth_agl_m``
and the speed (about ``relief_change * speed^2 / smooth_agl_m^2``).

:class:`Turbulence` adds seeded wind: a first-order Gauss-Markov (Dryden-like) gust per axis
plus a mean wind.
"""

from __future__ import annotations

import bisect
import functools
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from scenes._validation import finite, positive
from scenes.terrain import Terrain

_DEFAULT_SMOOTH_AGL_M = 80.0  # horizontal length over which the height profile is smoothed
_ORBIT_CENTRIPETAL_FRACTION = 0.8  # orbit speed keeps v^2/r <= 0.8 a_max (0.6 a_max to ramp)
_REVERSAL_MARGIN_RAD = 1e-3  # corners closer than this to a full reversal are rejected
_COLLINEAR_RAD = 1e-9  # corners below this turn angle get no fillet
_MIN_SEGMENT_M = 1e-9  # shorter path pieces are dropped
_JOIN_TOL_M = 1e-6  # chain: position gap joined without a bridge
_JOIN_TOL_M_S = 1e-6  # chain: speed regarded as rest / velocity jump allowed
_JOIN_TOL_RAD = 1e-9  # chain: yaw jump joined without a bridge
_DEFAULT_YAW_RATE_RAD_S = math.radians(30.0)  # chain: yaw rate of the hover turns between pieces
_DEFAULT_MAX_GAP_M = 25.0  # chain: largest gap bridged by a hover transfer
_GM_BLOCK_STEPS = 64  # Gauss-Markov grids are generated lazily in blocks of this many steps


class FlightError(ValueError):
    """Invalid trajectory or wind input; the message names the argument and the bad value."""


@dataclass(frozen=True)
class FlightSample:
    """The reference state at one time.

    Attributes:
        time_s: time since the trajectory's start, seconds.
        position_m: (3,) world ENU position, metres.
        velocity_m_s: (3,) world velocity, m/s.
        acceleration_m_s2: (3,) world acceleration (kinematic, gravity not included), m/s^2.
        yaw_rad: heading of the body ``+x`` axis, counter-clockwise from east, in [-pi, pi).
        yaw_rate_rad_s: time derivative of the yaw, rad/s.
    """

    time_s: float
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    acceleration_m_s2: np.ndarray
    yaw_rad: float
    yaw_rate_rad_s: float


class Trajectory(ABC):
    """A reference trajectory (module docstring for the conventions).

    :meth:`sample` costs about 0.2 ms (numpy overhead on one time); a control loop on a fixed
    step should tabulate once with :meth:`sample_many` (about 1 microsecond per time).
    """

    @property
    @abstractmethod
    def duration_s(self) -> float:
        """Time from the start (at rest) to the end (at rest), seconds."""

    @abstractmethod
    def _evaluate(self, times_s: np.ndarray) -> dict[str, np.ndarray]:
        """Evaluate at validated (T,) times; the keys of :meth:`sample_many`."""

    def sample_many(self, times_s: np.ndarray) -> dict[str, np.ndarray]:
        """Evaluate at many times.

        Args:
            times_s: (T,) times, seconds (a scalar is taken as (1,)); any finite values.

        Returns:
            Arrays keyed like :class:`FlightSample`'s fields: ``time_s`` (T,), ``position_m``,
            ``velocity_m_s``, ``acceleration_m_s2`` (T, 3), ``yaw_rad``, ``yaw_rate_rad_s`` (T,).
        """
        t = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
        if t.ndim != 1:
            raise FlightError(f"times_s: expected a scalar or shape (T,), got {t.shape}")
        if not np.all(np.isfinite(t)):
            bad = int(np.argmax(~np.isfinite(t)))
            raise FlightError(f"times_s[{bad}]: non-finite time {t[bad]}")
        out = self._evaluate(t)
        out["time_s"] = t
        out["yaw_rad"] = _wrap(out["yaw_rad"])
        return out

    def sample(self, time_s: float) -> FlightSample:
        """The reference state at one time (see :meth:`sample_many`)."""
        try:
            t = float(time_s)
        except (TypeError, ValueError) as exc:
            raise FlightError(f"time_s: not a number ({time_s!r})") from exc
        if not math.isfinite(t):
            raise FlightError(f"time_s: non-finite time {time_s!r}")
        return self._sample_one(t)

    def _sample_one(self, t: float) -> FlightSample:
        """One validated time; subclasses may override with a faster scalar path."""
        s = self.sample_many(np.array([t]))
        return FlightSample(
            time_s=t,
            position_m=s["position_m"][0],
            velocity_m_s=s["velocity_m_s"][0],
            acceleration_m_s2=s["acceleration_m_s2"][0],
            yaw_rad=float(s["yaw_rad"][0]),
            yaw_rate_rad_s=float(s["yaw_rate_rad_s"][0]),
        )

    @property
    def start(self) -> FlightSample:
        """The state at ``t = 0``."""
        return self.sample(0.0)

    @property
    def end(self) -> FlightSample:
        """The state at ``t = duration_s`` (at rest for the trajectories built here)."""
        return self.sample(self.duration_s)


# --------------------------------------------------------------------------- validation


def _positive(name: str, value: Any) -> float:
    return positive(name, value, FlightError)


def _finite_number(name: str, value: Any) -> float:
    return finite(name, value, FlightError)


def _point(name: str, value: Any, sizes: tuple[int, ...] = (2, 3)) -> np.ndarray:
    try:
        p = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FlightError(f"{name}: not a numeric array ({exc})") from exc
    if p.ndim != 1 or p.shape[0] not in sizes:
        raise FlightError(
            f"{name}: expected shape {' or '.join(f'({n},)' for n in sizes)}, got {p.shape}"
        )
    if not np.all(np.isfinite(p)):
        raise FlightError(f"{name}: non-finite value in {p.tolist()}")
    return p


def _axis3(name: str, value: Any, *, allow_zero: bool) -> np.ndarray:
    try:
        v = np.broadcast_to(np.asarray(value, dtype=np.float64), (3,)).copy()
    except (TypeError, ValueError) as exc:
        raise FlightError(f"{name}: expected a number or shape (3,), got {value!r}") from exc
    bad = ~np.isfinite(v) | (v < 0.0) | ((v == 0.0) & (not allow_zero))
    if np.any(bad):
        i = int(np.argmax(bad))
        rel = ">= 0" if allow_zero else "> 0"
        raise FlightError(f"{name}[{i}]: must be finite and {rel}, got {v[i]!r}")
    return v


def _check_in_extent(name: str, xy: np.ndarray, terrain: Terrain | None) -> None:
    if terrain is None:
        return
    x0, x1, y0, y1 = terrain.extent_m
    out = (xy[:, 0] < x0) | (xy[:, 0] > x1) | (xy[:, 1] < y0) | (xy[:, 1] > y1)
    if np.any(out):
        i = int(np.argmax(out))
        raise FlightError(
            f"{name}[{i}]: (x, y) = ({xy[i, 0]:.6g}, {xy[i, 1]:.6g}) m lies outside the terrain "
            f"extent x [{x0:.6g}, {x1:.6g}], y [{y0:.6g}, {y1:.6g}]"
        )


def _altitude_mode(value: Any) -> str:
    if value not in ("agl", "absolute"):
        raise FlightError(f"altitude_mode: must be 'agl' or 'absolute', got {value!r}")
    return str(value)


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


# --------------------------------------------------------------------------- horizontal path


@dataclass(frozen=True)
class _Path:
    """Straight lines and circular arcs, each from ``p0`` at heading ``heading0``.

    Segment ``j`` covers arc lengths ``[s0[j], s0[j] + length[j]]``; ``curvature`` is signed
    (positive turns left, 0 for a line).
    """

    s0: np.ndarray
    length: np.ndarray
    p0: np.ndarray
    heading0: np.ndarray
    curvature: np.ndarray

    @property
    def total_m(self) -> float:
        return float(self.s0[-1] + self.length[-1])

    def at(self, seg: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (n, 2), heading (n,) and curvature (n,) at distance ``u`` into ``seg``."""
        k = self.curvature[seg]
        psi0 = self.heading0[seg]
        half = 0.5 * k * u
        safe = np.where(half == 0.0, 1.0, half)
        chord = np.where(half == 0.0, u, u * np.sin(safe) / safe)  # 2 sin(k u / 2) / k
        mid = psi0 + half
        xy = self.p0[seg].copy()
        xy[:, 0] += chord * np.cos(mid)
        xy[:, 1] += chord * np.sin(mid)
        return xy, psi0 + k * u, k

    def at_s(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = np.clip(s, 0.0, self.total_m)
        seg = np.clip(np.searchsorted(self.s0, s, side="right") - 1, 0, self.s0.size - 1)
        u = np.clip(s - self.s0[seg], 0.0, self.length[seg])
        return self.at(seg, u)


class _PathBuilder:
    def __init__(self, start_xy: np.ndarray, heading: float) -> None:
        self.p = np.asarray(start_xy, dtype=np.float64)
        self.heading = heading
        self.s = 0.0
        self.segs: list[tuple[float, float, np.ndarray, float, float]] = []
        self.fractions: list[float] = []

    def line_to(self, xy: np.ndarray) -> None:
        d = np.asarray(xy, dtype=np.float64) - self.p
        length = float(np.hypot(d[0], d[1]))
        if length > _MIN_SEGMENT_M:
            self.heading = math.atan2(d[1], d[0])
            self.segs.append((self.s, length, self.p, self.heading, 0.0))
            self.fractions.append(1.0)
            self.s += length
        self.p = np.asarray(xy, dtype=np.float64)

    def arc(self, curvature: float, length: float, centripetal_fraction: float = 1.0) -> None:
        if length <= _MIN_SEGMENT_M:
            return
        self.segs.append((self.s, length, self.p, self.heading, curvature))
        self.fractions.append(centripetal_fraction)
        half = 0.5 * curvature * length
        chord = length * math.sin(half) / half if half != 0.0 else length
        mid = self.heading + half
        self.p = self.p + chord * np.array([math.cos(mid), math.sin(mid)])
        self.heading += curvature * length
        self.s += length

    def build(self) -> _Path:
        if not self.segs:
            raise FlightError("waypoints_m: the path has zero length")
        s0, length, p0, h0, k = zip(*self.segs, strict=True)
        return _Path(np.array(s0), np.array(length), np.array(p0), np.array(h0), np.array(k))


def _polyline_path(xy: np.ndarray, radius_m: float) -> tuple[_PathBuilder, np.ndarray]:
    """Filleted polyline: the path's builder and the waypoints' arc lengths (N,)."""
    d = np.diff(xy, axis=0)
    legs = np.hypot(d[:, 0], d[:, 1])
    for i in np.flatnonzero(legs <= _MIN_SEGMENT_M):
        raise FlightError(
            f"waypoints_m[{i + 1}]: repeats waypoint {i} horizontally ({xy[i].tolist()})"
        )
    unit = d / legs[:, None]
    b = _PathBuilder(xy[0], math.atan2(unit[0, 1], unit[0, 0]))
    s_wp = np.zeros(xy.shape[0])
    for i in range(1, xy.shape[0] - 1):
        u_in, u_out = unit[i - 1], unit[i]
        theta = math.atan2(u_in[0] * u_out[1] - u_in[1] * u_out[0], float(u_in @ u_out))
        if abs(theta) > math.pi - _REVERSAL_MARGIN_RAD:
            raise FlightError(
                f"waypoints_m[{i}]: the path reverses direction there ({math.degrees(theta):.1f}"
                " deg turn); add an intermediate waypoint"
            )
        if abs(theta) < _COLLINEAR_RAD:
            b.line_to(xy[i])
            s_wp[i] = b.s
            continue
        tan_half = math.tan(0.5 * abs(theta))
        r = min(radius_m, 0.5 * min(legs[i - 1], legs[i]) / tan_half)
        b.line_to(xy[i] - u_in * (r * tan_half))
        s_wp[i] = b.s + 0.5 * r * abs(theta)
        b.arc(math.copysign(1.0 / r, theta), r * abs(theta))
        b.p = xy[i] + u_out * (r * tan_half)  # exact tangent point (removes rounding drift)
    b.line_to(xy[-1])
    s_wp[-1] = b.s
    return b, s_wp


# --------------------------------------------------------------------------- speed profile


@dataclass(frozen=True)
class _Timing:
    """Constant-acceleration phases: from ``t0`` at ``s0``, speed ``v0``, acceleration ``acc``."""

    t0: np.ndarray
    s0: np.ndarray
    v0: np.ndarray
    acc: np.ndarray
    seg: np.ndarray
    duration_s: float

    def at(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """Arc length, speed, tangential acceleration and segment at times ``t``."""
        tc = np.minimum(np.maximum(t, 0.0), self.duration_s)
        i = np.maximum(np.searchsorted(self.t0, tc, side="right") - 1, 0)
        tau = tc - self.t0[i]
        a = self.acc[i]
        v = np.maximum(self.v0[i] + a * tau, 0.0)
        s = self.s0[i] + self.v0[i] * tau + 0.5 * a * tau**2
        moving = (t >= 0.0) & (t < self.duration_s)
        return s, np.where(moving, v, 0.0), np.where(moving, a, 0.0), self.seg[i]


def _plan_speed(path: _Path, speed: float, accel: float, fractions: np.ndarray) -> _Timing:
    k = np.abs(path.curvature)
    with np.errstate(divide="ignore"):
        cap = np.where(k > 0.0, np.minimum(speed, np.sqrt(fractions * accel / k)), speed)
    tangential = np.sqrt(np.clip(accel**2 - (cap**2 * k) ** 2, 0.0, None))
    tangential[tangential < 1e-9 * accel] = 0.0
    m = path.length.size
    node = np.empty(m + 1)
    node[1:-1] = np.minimum(cap[:-1], cap[1:])
    node[0] = node[-1] = 0.0
    for j in range(m - 1, -1, -1):  # can still brake to the next node
        node[j] = min(node[j], math.sqrt(node[j + 1] ** 2 + 2.0 * tangential[j] * path.length[j]))
    for j in range(m):  # can reach the next node
        node[j + 1] = min(
            node[j + 1], math.sqrt(node[j] ** 2 + 2.0 * tangential[j] * path.length[j])
        )
    t0, s0, v0, acc, seg = [], [], [], [], []
    t = 0.0

    def phase(j: int, offset: float, v: float, a: float, dur: float) -> None:
        nonlocal t
        if dur > 0.0:
            t0.append(t)
            s0.append(float(path.s0[j]) + offset)
            v0.append(v)
            acc.append(a)
            seg.append(j)
            t += dur

    for j in range(m):
        length, a, va, vb = float(path.length[j]), float(tangential[j]), node[j], node[j + 1]
        if a == 0.0:
            v = 0.5 * (va + vb)
            if v <= 0.0:
                raise FlightError("waypoints_m: a segment cannot be flown (internal planner error)")
            phase(j, 0.0, v, 0.0, length / v)
            continue
        vp = math.sqrt(min(cap[j] ** 2, 0.5 * (va**2 + vb**2) + a * length))
        up = max(vp**2 - va**2, 0.0) / (2.0 * a)
        down = max(vp**2 - vb**2, 0.0) / (2.0 * a)
        cruise = max(length - up - down, 0.0)
        phase(j, 0.0, va, a, max(vp - va, 0.0) / a)
        if cruise > 0.0:
            phase(j, up, vp, 0.0, cruise / vp)
        phase(j, up + cruise, vp, -a, max(vp - vb, 0.0) / a)
    if not t0:
        raise FlightError("waypoints_m: the path has zero length")
    return _Timing(
        np.array(t0), np.array(s0), np.array(v0), np.array(acc), np.array(seg, dtype=np.intp), t
    )


# --------------------------------------------------------------------------- height profile


@dataclass(frozen=True)
class _Height:
    """Uniform cubic B-spline ``z(s)`` with knots ``k h``, control points ``c[k + 1]``."""

    knot_m: float
    control_m: np.ndarray
    total_m: float

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``z`` (m), ``dz/ds`` and ``d2z/ds2`` (1/m) at arc lengths ``s``."""
        h = self.knot_m
        u = np.minimum(np.maximum(s, 0.0), self.total_m) / h
        i = np.minimum(u.astype(np.intp), self.control_m.size - 4)  # u >= 0: floor
        t = u - i
        c0, c1, c2, c3 = (self.control_m[i + j] for j in range(4))
        t2 = t * t
        t3 = t2 * t
        m = 1.0 - t
        z = c0 * (m * m * m) + c1 * (3 * t3 - 6 * t2 + 4) + c2 * (3 * (t + t2 - t3) + 1) + c3 * t3
        # derivatives from differences of the control points: exactly 0 on flat stretches
        d0, d1, d2 = c1 - c0, c2 - c1, c3 - c2
        dz = (0.5 * d0 * (m * m) + d1 * (t - t2 + 0.5) + 0.5 * d2 * t2) / h
        ddz = ((d1 - d0) * m + (d2 - d1) * t) / (h * h)
        return z / 6.0, dz, ddz


def _upper_elevation(terrain: Terrain, xy: np.ndarray, reach_m: float) -> np.ndarray:
    """An upper bound of the bilinear terrain within ``reach_m`` of each point: (n, 2) -> (n,).

    The elevation at the point plus ``reach_m`` times a bound on the terrain's gradient over
    the 3 x 3 sample quads around the point's quad (which hold every point within one sample
    spacing, ``reach_m <= resolution_m``).
    """
    z = terrain.elevation_m
    ny, nx = terrain.shape
    res = terrain.resolution_m
    gx = np.abs(np.diff(z, axis=1))  # (ny, nx - 1)
    gy = np.abs(np.diff(z, axis=0))  # (ny - 1, nx)
    grad = np.hypot(np.maximum(gx[:-1], gx[1:]), np.maximum(gy[:, :-1], gy[:, 1:])) / res
    padded = np.pad(grad, 1, mode="edge")  # (ny + 1, nx + 1), quad (r, c) at [r + 1, c + 1]
    block = sliding_window_view(padded, (3, 3)).max(axis=(-2, -1))  # (ny - 1, nx - 1)
    fc = np.clip((xy[:, 0] - terrain.origin_m[0]) / res - 0.5, 0, nx - 1)
    fr = np.clip((xy[:, 1] - terrain.origin_m[1]) / res - 0.5, 0, ny - 1)
    c0 = np.minimum(np.floor(fc).astype(np.intp), nx - 2)
    r0 = np.minimum(np.floor(fr).astype(np.intp), ny - 2)
    return terrain.elevation_at(xy) + reach_m * block[r0, c0]


def _height_profile(
    path: _Path,
    s_wp: np.ndarray,
    alt_wp: np.ndarray,
    mode: str,
    terrain: Terrain | None,
    smooth_m: float,
    smoothing: str,
) -> _Height:
    total = path.total_m
    h = smooth_m / 4.0
    n_knots = max(1, math.ceil(total / h - 1e-9))
    res = terrain.resolution_m if (terrain is not None and mode == "agl") else h
    m = 2 * max(2, math.ceil(4.0 * h / res))  # fine samples per knot (even), spacing <= res / 8
    ds = h / m
    s_f = -3.0 * h + np.arange((n_knots + 7) * m + 1) * ds  # covers every control window
    alt_f = np.interp(s_f, s_wp, alt_wp)
    n_c = n_knots + 4  # control points for knots -1 .. n_knots + 2
    centre = (np.arange(n_c) + 2) * m  # fine index of knot k = index - 1
    half = m // 2
    mean_alt = sliding_window_view(alt_f, m + 1)[centre - half].mean(-1)
    ground = np.zeros(n_c)
    if mode == "agl" and terrain is not None:
        xy, _, _ = path.at_s(s_f)
        if smoothing == "envelope":
            z_f = _upper_elevation(terrain, xy, 0.5 * ds)
            ground = sliding_window_view(z_f, 4 * m + 1)[centre - 2 * m].max(-1)
        else:
            z_f = terrain.elevation_at(xy)
            ground = sliding_window_view(z_f, m + 1)[centre - half].mean(-1)
    return _Height(h, ground + mean_alt, total)


# --------------------------------------------------------------------------- yaw


def _yaw_spec(value: Any) -> tuple[str, Any]:
    if isinstance(value, str):
        if value in ("velocity", "fixed"):
            return value, None
    elif isinstance(value, tuple) and len(value) == 2 and value[0] == "facing":
        return "facing", _point("yaw_mode[1]", value[1])[:2]
    elif isinstance(value, tuple) and len(value) == 2 and value[0] == "fixed":
        return "fixed", _finite_number("yaw_mode[1]", value[1])
    raise FlightError(
        "yaw_mode: must be 'velocity', 'fixed', ('fixed', yaw_rad) or ('facing', point_m), "
        f"got {value!r}"
    )


class _PathTrajectory(Trajectory):
    """A path flown on a planned speed profile with a B-spline height (module docstring)."""

    def __init__(self, path: _Path, timing: _Timing, height: _Height, yaw: tuple[str, Any]):
        self._path, self._timing, self._height = path, timing, height
        kind, value = yaw
        if kind == "fixed" and value is None:
            value = float(path.heading0[0])
        self._yaw = (kind, value)
        self._scalar = (  # plain-float copies for _sample_one
            [
                timing.t0.tolist(),
                timing.s0.tolist(),
                timing.v0.tolist(),
                timing.acc.tolist(),
                timing.seg.tolist(),
            ],
            [
                path.s0.tolist(),
                path.length.tolist(),
                path.p0[:, 0].tolist(),
                path.p0[:, 1].tolist(),
                path.heading0.tolist(),
                path.curvature.tolist(),
            ],
            (height.knot_m, height.control_m.tolist(), height.total_m),
        )

    @property
    def duration_s(self) -> float:
        """Time from the start (at rest) to the end (at rest), seconds."""
        return self._timing.duration_s

    @property
    def path_length_m(self) -> float:
        """Horizontal length of the path, metres."""
        return self._path.total_m

    def _sample_one(self, t: float) -> FlightSample:
        """Scalar twin of :meth:`_evaluate` in plain floats (about 10x faster for one time)."""
        tm, path, ht = self._scalar
        duration = self._timing.duration_s
        tc = min(max(t, 0.0), duration)
        i = max(bisect.bisect_right(tm[0], tc) - 1, 0)
        tau = tc - tm[0][i]
        a_t, v0 = tm[3][i], tm[2][i]
        s = tm[1][i] + v0 * tau + 0.5 * a_t * tau * tau
        v = max(v0 + a_t * tau, 0.0)
        if not 0.0 <= t < duration:
            v = a_t = 0.0
        j = tm[4][i]
        s0, length, px, py, psi0, kappa = (col[j] for col in path)
        u = min(max(s - s0, 0.0), length)
        half = 0.5 * kappa * u
        chord = u if half == 0.0 else u * math.sin(half) / half
        x = px + chord * math.cos(psi0 + half)
        y = py + chord * math.sin(psi0 + half)
        psi = psi0 + kappa * u
        cos, sin = math.cos(psi), math.sin(psi)
        knot, control, total = ht
        uh = min(max(s, 0.0), total) / knot
        k = min(int(uh), len(control) - 4)
        w = uh - k
        c0, c1, c2, c3 = control[k : k + 4]
        w2, m = w * w, 1.0 - w
        w3 = w2 * w
        z = c0 * m * m * m + c1 * (3 * w3 - 6 * w2 + 4) + c2 * (3 * (w + w2 - w3) + 1) + c3 * w3
        d0, d1, d2 = c1 - c0, c2 - c1, c3 - c2
        dz = (0.5 * d0 * (m * m) + d1 * (w - w2 + 0.5) + 0.5 * d2 * w2) / knot
        ddz = ((d1 - d0) * m + (d2 - d1) * w) / (knot * knot)
        vel = (v * cos, v * sin, dz * v)
        centripetal = v * v * kappa
        acc = (a_t * cos - centripetal * sin, a_t * sin + centripetal * cos, ddz * v * v + dz * a_t)
        kind, value = self._yaw
        if kind == "velocity":
            yaw, rate = psi, kappa * v
        elif kind == "fixed":
            yaw, rate = float(value), 0.0
        else:
            dx, dy = float(value[0]) - x, float(value[1]) - y
            yaw = math.atan2(dy, dx)
            rate = (dy * vel[0] - dx * vel[1]) / max(dx * dx + dy * dy, 1e-12)
        return FlightSample(
            time_s=t,
            position_m=np.array([x, y, z / 6.0]),
            velocity_m_s=np.array(vel),
            acceleration_m_s2=np.array(acc),
            yaw_rad=(yaw + math.pi) % (2.0 * math.pi) - math.pi,
            yaw_rate_rad_s=rate,
        )

    def _evaluate(self, times_s: np.ndarray) -> dict[str, np.ndarray]:
        s, v, a_t, seg = self._timing.at(times_s)
        u = np.minimum(np.maximum(s - self._path.s0[seg], 0.0), self._path.length[seg])
        xy, psi, kappa = self._path.at(seg, u)
        cos, sin = np.cos(psi), np.sin(psi)
        z, dz, ddz = self._height.at(s)
        n = s.size
        pos, vel, acc = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
        pos[:, :2], pos[:, 2] = xy, z
        vel[:, 0], vel[:, 1], vel[:, 2] = v * cos, v * sin, dz * v
        centripetal = v * v * kappa  # along the left normal (-sin, cos)
        acc[:, 0] = a_t * cos - centripetal * sin
        acc[:, 1] = a_t * sin + centripetal * cos
        acc[:, 2] = ddz * v * v + dz * a_t
        kind, value = self._yaw
        if kind == "velocity":
            yaw, rate = psi, kappa * v
        elif kind == "fixed":
            yaw, rate = np.full(n, value), np.zeros(n)
        else:
            dx, dy = value[0] - xy[:, 0], value[1] - xy[:, 1]
            yaw = np.arctan2(dy, dx)
            rate = (dy * vel[:, 0] - dx * vel[:, 1]) / np.maximum(dx * dx + dy * dy, 1e-12)
        return {
            "position_m": pos,
            "velocity_m_s": vel,
            "acceleration_m_s2": acc,
            "yaw_rad": yaw,
            "yaw_rate_rad_s": rate,
        }


def _build(
    builder: _PathBuilder,
    s_wp: np.ndarray | None,
    alt_wp: np.ndarray,
    *,
    speed: float,
    accel: float,
    mode: str,
    terrain: Terrain | None,
    smooth_m: float,
    smoothing: str,
    yaw: tuple[str, Any],
) -> _PathTrajectory:
    path = builder.build()
    if s_wp is None:
        s_wp = np.array([0.0, path.total_m])
    if smoothing not in ("envelope", "mean"):
        raise FlightError(f"agl_smoothing: must be 'envelope' or 'mean', got {smoothing!r}")
    timing = _plan_speed(path, speed, accel, np.array(builder.fractions))
    height = _height_profile(path, s_wp, alt_wp, mode, terrain, smooth_m, smoothing)
    return _PathTrajectory(path, timing, height, yaw)


# --------------------------------------------------------------------------- public builders


def waypoint_trajectory(
    waypoints_m: np.ndarray,
    *,
    speed_m_s: float,
    altitude_m: float | None = None,
    altitude_mode: str = "agl",
    terrain: Terrain | None = None,
    max_accel_m_s2: float = 2.0,
    yaw_mode: str | tuple[str, Any] = "velocity",
    smooth_agl_m: float = _DEFAULT_SMOOTH_AGL_M,
    agl_smoothing: str = "envelope",
) -> Trajectory:
    """Fly through waypoints at a constant ground speed, with filleted corners.

    Starts at rest at the first waypoint and stops at the last; the corners are cut by
    circular fillets (module docstring), so the path passes near, not through, the inner
    waypoints. Heights are smoothed along the path and pass near the waypoint altitudes.

    Args:
        waypoints_m: (N, 2) world xy metres with ``altitude_m``, or (N, 3) whose third column is
            the altitude of each waypoint (interpolated along the path), N >= 2.
        speed_m_s: horizontal cruise speed, m/s (> 0).
        altitude_m: height for (N, 2) waypoints, metres; must be None for (N, 3).
        altitude_mode: ``"agl"`` (above the terrain, or above ``z = 0`` without a terrain) or
            ``"absolute"`` (world z).
        terrain: the ground; when given, every waypoint must lie within its extent.
        max_accel_m_s2: bound on the horizontal acceleration, m/s^2 (> 0).
        yaw_mode: ``"velocity"`` (nose along the path), ``"fixed"`` (the first leg's heading),
            ``("fixed", yaw_rad)``, or ``("facing", point_m)`` (nose towards a (2,) or (3,)
            world point; the path must not pass over it).
        smooth_agl_m: horizontal smoothing length of the height profile, metres (> 0).
        agl_smoothing: ``"envelope"`` (never below ``altitude_m`` AGL) or ``"mean"``.

    Raises:
        FlightError: naming the argument and the offending value or waypoint index.
    """
    speed = _positive("speed_m_s", speed_m_s)
    accel = _positive("max_accel_m_s2", max_accel_m_s2)
    smooth = _positive("smooth_agl_m", smooth_agl_m)
    mode = _altitude_mode(altitude_mode)
    yaw = _yaw_spec(yaw_mode)
    try:
        wp = np.asarray(waypoints_m, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FlightError(f"waypoints_m: not a numeric array ({exc})") from exc
    if wp.ndim != 2 or wp.shape[1] not in (2, 3):
        raise FlightError(f"waypoints_m: expected shape (N, 2) or (N, 3), got {wp.shape}")
    if wp.shape[0] < 2:
        raise FlightError(f"waypoints_m: need at least 2 waypoints, got {wp.shape[0]}")
    bad = ~np.all(np.isfinite(wp), axis=1)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise FlightError(f"waypoints_m[{i}]: non-finite coordinate in {wp[i].tolist()}")
    if wp.shape[1] == 3:
        if altitude_m is not None:
            raise FlightError("altitude_m: must be None when waypoints_m gives altitudes (N, 3)")
        alt = wp[:, 2].copy()
    else:
        if altitude_m is None:
            raise FlightError("altitude_m: required with (N, 2) waypoints_m")
        alt = np.full(wp.shape[0], _finite_number("altitude_m", altitude_m))
    xy = wp[:, :2]
    _check_in_extent("waypoints_m", xy, terrain)
    builder, s_wp = _polyline_path(xy, speed**2 / accel)
    return _build(
        builder,
        s_wp,
        alt,
        speed=speed,
        accel=accel,
        mode=mode,
        terrain=terrain,
        smooth_m=smooth,
        smoothing=agl_smoothing,
        yaw=yaw,
    )


def lawnmower(
    area_m: tuple[float, float, float, float],
    *,
    spacing_m: float,
    altitude_m: float,
    speed_m_s: float,
    terrain: Terrain | None = None,
    altitude_mode: str = "agl",
    heading: str = "x",
    margin_m: float = 0.0,
    **kw: Any,
) -> Trajectory:
    """Boustrophedon coverage of a rectangle (built on :func:`waypoint_trajectory`).

    The lines run along world ``heading`` (``"x"``: east-west lines stacked northwards;
    ``"y"``: north-south lines stacked eastwards), alternating direction, starting at the
    area's ``x_min`` (``"x"``) or ``y_min`` (``"y"``) end of the first line. There are
    ``n = ceil(width / spacing_m)`` lines ``width / n <= spacing_m`` apart, the first and last
    half that from the edges, so swaths of ``spacing_m`` cover the area. Each line extends
    ``margin_m`` beyond the area at both ends (turns outside the area); the short legs between
    lines make the turns, whose fillets are at most half the line spacing in radius.

    Args:
        area_m: ``(x_min, x_max, y_min, y_max)`` world metres.
        spacing_m: largest distance between lines, metres (> 0).
        altitude_m: height in ``altitude_mode``, metres.
        speed_m_s: horizontal speed along the lines, m/s (> 0).
        terrain: the ground; the lines (with margins) must lie within its extent.
        altitude_mode: ``"agl"`` or ``"absolute"``.
        heading: ``"x"`` or ``"y"``, the direction of the lines.
        margin_m: along-line overshoot beyond the area at each end, metres (may be negative).
        **kw: passed on to :func:`waypoint_trajectory` (``max_accel_m_s2``, ``yaw_mode``,
            ``smooth_agl_m``, ``agl_smoothing``).

    Raises:
        FlightError: naming the argument and the offending value.
    """
    try:
        x_min, x_max, y_min, y_max = (float(v) for v in area_m)
    except (TypeError, ValueError) as exc:
        raise FlightError(f"area_m: need (x_min, x_max, y_min, y_max), got {area_m!r}") from exc
    if not all(math.isfinite(v) for v in (x_min, x_max, y_min, y_max)):
        raise FlightError(f"area_m: non-finite bound in {area_m!r}")
    if not (x_min < x_max and y_min < y_max):
        raise FlightError(f"area_m: need x_min < x_max and y_min < y_max, got {area_m!r}")
    spacing = _positive("spacing_m", spacing_m)
    margin = _finite_number("margin_m", margin_m)
    if heading not in ("x", "y"):
        raise FlightError(f"heading: must be 'x' or 'y', got {heading!r}")
    (a0, a1), (c0, c1) = ((x_min, x_max), (y_min, y_max))
    if heading == "y":
        (a0, a1), (c0, c1) = (c0, c1), (a0, a1)
    if a1 - a0 + 2.0 * margin <= 0.0:
        raise FlightError(f"margin_m: {margin_m!r} leaves no line length inside area {area_m!r}")
    n = max(1, math.ceil((c1 - c0) / spacing - 1e-9))
    step = (c1 - c0) / n
    rows = []
    for i in range(n):
        c = c0 + (i + 0.5) * step
        ends = (a0 - margin, a1 + margin) if i % 2 == 0 else (a1 + margin, a0 - margin)
        rows.extend((e, c) for e in ends)
    wp = np.array(rows)
    if heading == "y":
        wp = wp[:, ::-1].copy()
    if terrain is not None:
        try:
            _check_in_extent("waypoints_m", wp, terrain)
        except FlightError as exc:
            raise FlightError(f"area_m / margin_m: a lawnmower line end {exc}") from exc
    return waypoint_trajectory(
        wp,
        speed_m_s=speed_m_s,
        altitude_m=altitude_m,
        altitude_mode=altitude_mode,
        terrain=terrain,
        **kw,
    )


def orbit(
    centre_m: np.ndarray,
    *,
    radius_m: float,
    altitude_m: float,
    speed_m_s: float,
    turns: float = 1.0,
    clockwise: bool = False,
    terrain: Terrain | None = None,
    altitude_mode: str = "agl",
    yaw: str = "facing_centre",
    entry: bool = True,
    entry_from_m: np.ndarray | None = None,
    start_angle_rad: float = 0.0,
    max_accel_m_s2: float = 2.0,
    smooth_agl_m: float = _DEFAULT_SMOOTH_AGL_M,
    agl_smoothing: str = "envelope",
) -> Trajectory:
    """Circle a point, nose towards it (so a forward camera keeps it in view).

    On the circle the speed is ``min(speed_m_s, sqrt(0.8 max_accel radius))``, which leaves
    ``0.6 max_accel`` for speeding up and slowing down along the circle. The orbit ends at rest
    on the circle after ``turns`` turns (counted from where the circle is joined).

    Entry (where the trajectory starts, at rest):

    * ``entry_from_m`` given: at that point (outside the circle), flying straight to the
      circle's tangent point for the orbit's direction;
    * else ``entry=True``: on the tangent at the ``start_angle_rad`` point of the circle, just
      far enough back to reach the orbit speed at the circle;
    * else on the circle at ``start_angle_rad``, speeding up along it.

    Args:
        centre_m: (2,) or (3,) world point (only x, y are used; z lets a fire position be
            passed directly).
        radius_m: orbit radius, metres (> 0).
        altitude_m: height in ``altitude_mode``, metres.
        speed_m_s: horizontal speed, m/s (> 0).
        turns: number of turns (> 0).
        clockwise: direction seen from above (default counter-clockwise).
        terrain: the ground; the circle and the entry point must lie within its extent.
        altitude_mode: ``"agl"`` or ``"absolute"``.
        yaw: ``"facing_centre"`` or ``"velocity"``.
        entry: straight tangent run-up (see above).
        entry_from_m: (2,) or (3,) start point (only x, y are used), or None.
        start_angle_rad: angle of the join point seen from the centre, counter-clockwise from
            east (ignored with ``entry_from_m``).
        max_accel_m_s2: bound on the horizontal acceleration, m/s^2 (> 0).
        smooth_agl_m: horizontal smoothing length of the height profile, metres (> 0).
        agl_smoothing: ``"envelope"`` or ``"mean"`` (module docstring).

    Raises:
        FlightError: naming the argument and the offending value.
    """
    c = _point("centre_m", centre_m)[:2]
    r = _positive("radius_m", radius_m)
    speed = _positive("speed_m_s", speed_m_s)
    n_turns = _positive("turns", turns)
    accel = _positive("max_accel_m_s2", max_accel_m_s2)
    smooth = _positive("smooth_agl_m", smooth_agl_m)
    alt = _finite_number("altitude_m", altitude_m)
    mode = _altitude_mode(altitude_mode)
    phi = _finite_number("start_angle_rad", start_angle_rad)
    if yaw == "facing_centre":
        yaw_spec: tuple[str, Any] = ("facing", c)
    elif yaw == "velocity":
        yaw_spec = ("velocity", None)
    else:
        raise FlightError(f"yaw: must be 'facing_centre' or 'velocity', got {yaw!r}")
    sense = -1.0 if clockwise else 1.0
    v_circle = min(speed, math.sqrt(_ORBIT_CENTRIPETAL_FRACTION * accel * r))
    if entry_from_m is not None:
        p = _point("entry_from_m", entry_from_m)[:2]
        dist = float(np.hypot(*(p - c)))
        if dist <= r * (1.0 + 1e-9):
            raise FlightError(
                f"entry_from_m: {p.tolist()} is not outside the circle (distance {dist:.6g} m "
                f"from the centre, radius {r:.6g} m)"
            )
        phi = math.atan2(p[1] - c[1], p[0] - c[0]) + sense * math.acos(r / dist)
    join = c + r * np.array([math.cos(phi), math.sin(phi)])
    heading = phi + sense * 0.5 * math.pi
    if entry_from_m is not None:
        start = p
    elif entry:
        run_up = v_circle**2 / (2.0 * accel)
        start = join - run_up * np.array([math.cos(heading), math.sin(heading)])
    else:
        start = join
    _check_in_extent("orbit start point", start[None], terrain)
    box = np.array([c - r, c + r, [c[0] - r, c[1] + r], [c[0] + r, c[1] - r]])
    _check_in_extent("centre_m / radius_m: circle box corner", box, terrain)
    b = _PathBuilder(start, heading)
    b.line_to(join)
    b.heading = heading
    b.arc(sense / r, n_turns * 2.0 * math.pi * r, _ORBIT_CENTRIPETAL_FRACTION)
    return _build(
        b,
        None,
        np.array([alt, alt]),
        speed=v_circle,
        accel=accel,
        mode=mode,
        terrain=terrain,
        smooth_m=smooth,
        smoothing=agl_smoothing,
        yaw=yaw_spec,
    )


# --------------------------------------------------------------------------- chaining


class _Transfer(Trajectory):
    """Rest-to-rest straight move and yaw turn on a cycloidal profile (zero end accelerations)."""

    def __init__(self, p_a, p_b, yaw_a: float, yaw_b: float, accel: float, yaw_rate: float):
        self._p_a = np.asarray(p_a, dtype=np.float64)
        self._delta = np.asarray(p_b, dtype=np.float64) - self._p_a
        self._yaw_a = yaw_a
        self._dyaw = float(_wrap(yaw_b - yaw_a))
        dist = float(np.linalg.norm(self._delta))
        # cycloid: peak acceleration 2 pi D / T^2, peak yaw rate 2 dpsi / T
        self._t = max(math.sqrt(2.0 * math.pi * dist / accel), 2.0 * abs(self._dyaw) / yaw_rate)

    @property
    def duration_s(self) -> float:
        """Time from the start (at rest) to the end (at rest), seconds."""
        return self._t

    def _evaluate(self, times_s: np.ndarray) -> dict[str, np.ndarray]:
        tau = np.clip(times_s / self._t, 0.0, 1.0)
        w = 2.0 * math.pi * tau
        sig = tau - np.sin(w) / (2.0 * math.pi)
        dsig = (1.0 - np.cos(w)) / self._t
        ddsig = 2.0 * math.pi * np.sin(w) / self._t**2
        return {
            "position_m": self._p_a + sig[:, None] * self._delta,
            "velocity_m_s": dsig[:, None] * self._delta,
            "acceleration_m_s2": ddsig[:, None] * self._delta,
            "yaw_rad": self._yaw_a + sig * self._dyaw,
            "yaw_rate_rad_s": dsig * self._dyaw,
        }


class _Chain(Trajectory):
    def __init__(self, pieces: list[Trajectory]) -> None:
        self._pieces = pieces
        self._starts = np.concatenate([[0.0], np.cumsum([p.duration_s for p in pieces])])
        self._start_list = self._starts.tolist()

    @property
    def duration_s(self) -> float:
        """Time from the start to the end, seconds."""
        return float(self._starts[-1])

    @property
    def piece_start_times_s(self) -> np.ndarray:
        """(P,) start time of each piece (the given trajectories and the bridges), seconds."""
        return self._starts[:-1].copy()

    def _sample_one(self, t: float) -> FlightSample:
        j = min(max(bisect.bisect_right(self._start_list, t) - 1, 0), len(self._pieces) - 1)
        local = self._pieces[j]._sample_one(t - self._start_list[j])
        return replace(local, time_s=t)

    def _evaluate(self, times_s: np.ndarray) -> dict[str, np.ndarray]:
        idx = np.clip(
            np.searchsorted(self._starts, times_s, side="right") - 1, 0, len(self._pieces) - 1
        )
        n = times_s.size
        out = {
            "position_m": np.empty((n, 3)),
            "velocity_m_s": np.empty((n, 3)),
            "acceleration_m_s2": np.empty((n, 3)),
            "yaw_rad": np.empty(n),
            "yaw_rate_rad_s": np.empty(n),
        }
        for j in np.unique(idx):
            sel = idx == j
            part = self._pieces[j].sample_many(times_s[sel] - self._starts[j])
            for key, arr in out.items():
                arr[sel] = part[key]
        return out


def chain(
    *trajectories: Trajectory,
    max_accel_m_s2: float = 2.0,
    max_yaw_rate_rad_s: float = _DEFAULT_YAW_RATE_RAD_S,
    max_gap_m: float = _DEFAULT_MAX_GAP_M,
) -> Trajectory:
    """Fly trajectories one after the other.

    Where one ends exactly where the next starts (same position, velocity and yaw) they are
    joined as they are. Otherwise both must be at rest there, and a hover bridge is inserted:
    a straight rest-to-rest move over the gap with a simultaneous yaw turn, on a cycloidal
    profile (continuous acceleration, zero at both ends) within ``max_accel_m_s2`` and
    ``max_yaw_rate_rad_s``. This joins, e.g., a transit and an :func:`orbit` whose smoothed
    heights differ a little.

    Args:
        *trajectories: at least one.
        max_accel_m_s2: acceleration bound of the bridges, m/s^2 (> 0).
        max_yaw_rate_rad_s: yaw-rate bound of the bridges, rad/s (> 0).
        max_gap_m: largest position gap bridged, metres (> 0); larger gaps are an error.

    Raises:
        FlightError: naming the trajectory index and the gap or the speed at the join.
    """
    if not trajectories:
        raise FlightError("trajectories: need at least one")
    for i, tr in enumerate(trajectories):
        if not isinstance(tr, Trajectory):
            raise FlightError(f"trajectories[{i}]: not a Trajectory ({type(tr).__name__})")
    accel = _positive("max_accel_m_s2", max_accel_m_s2)
    rate = _positive("max_yaw_rate_rad_s", max_yaw_rate_rad_s)
    gap_max = _positive("max_gap_m", max_gap_m)
    pieces: list[Trajectory] = [trajectories[0]]
    for i in range(1, len(trajectories)):
        a, b = trajectories[i - 1].end, trajectories[i].start
        gap = float(np.linalg.norm(b.position_m - a.position_m))
        dv = float(np.linalg.norm(b.velocity_m_s - a.velocity_m_s))
        dyaw = abs(float(_wrap(b.yaw_rad - a.yaw_rad)))
        if gap <= _JOIN_TOL_M and dv <= _JOIN_TOL_M_S and dyaw <= _JOIN_TOL_RAD:
            pieces.append(trajectories[i])
            continue
        for name, s in ((f"trajectories[{i - 1}] end", a), (f"trajectories[{i}] start", b)):
            speed = float(np.linalg.norm(s.velocity_m_s))
            if speed > _JOIN_TOL_M_S:
                raise FlightError(
                    f"{name}: must be at rest to be bridged, moves at {speed:.3g} m/s"
                )
        if gap > gap_max:
            raise FlightError(
                f"trajectories[{i}]: starts {gap:.3g} m from where trajectories[{i - 1}] ends "
                f"(max_gap_m = {gap_max:.3g})"
            )
        pieces.append(_Transfer(a.position_m, b.position_m, a.yaw_rad, b.yaw_rad, accel, rate))
        pieces.append(trajectories[i])
    return pieces[0] if len(pieces) == 1 else _Chain(pieces)


# --------------------------------------------------------------------------- turbulence


@functools.lru_cache(maxsize=32)
def _gm_block_kernel(ratio: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Block recursion of AR(1) processes with ``phi = exp(-ratio)``: ``(d, B, B)`` and ``(B, d)``.

    ``x[n + k] = lead[k - 1] x[n] + sum_j kernel[:, k - 1, j - 1] w[n + j]`` for ``k = 1 .. B``.
    """
    r = np.asarray(ratio)
    lag = np.arange(_GM_BLOCK_STEPS)[:, None] - np.arange(_GM_BLOCK_STEPS)[None, :]
    kernel = np.where(lag[None] >= 0, np.exp(-np.maximum(lag, 0)[None] * r[:, None, None]), 0.0)
    lead = np.exp(-np.arange(1, _GM_BLOCK_STEPS + 1)[:, None] * r)
    kernel.setflags(write=False)
    lead.setflags(write=False)
    return kernel, lead


class _GaussMarkovGrid:
    """Stationary first-order Gauss-Markov processes on the grid ``t_k = k dt`` (private).

    ``x[k + 1] = phi x[k] + sigma sqrt(1 - phi^2) w[k]`` per component, ``phi = exp(-dt / tau)``,
    ``x[0] ~ N(0, sigma^2)``: the exact discretisation, so every ``x[k]`` has variance
    ``sigma^2`` and lag-``j`` correlation ``phi^j``. Generated lazily in fixed blocks (the block
    recursion written as a triangular matrix product), so values depend only on ``rng``'s
    seed, never on which indices are asked for first. ``rng`` must be private to the process.
    """

    def __init__(
        self, rng: np.random.Generator, sigma: np.ndarray, tau_s: np.ndarray, dt_s: float
    ) -> None:
        self._rng = rng
        self._ratio = tuple(float(v) for v in dt_s / tau_s)
        self.phi = np.exp(-dt_s / tau_s)
        self._innovation = sigma * np.sqrt(-np.expm1(-2.0 * dt_s / tau_s))
        self._values = np.empty((_GM_BLOCK_STEPS + 1, sigma.size))
        self._values[0] = sigma * rng.standard_normal(sigma.shape)
        self._count = 1

    def at(self, k: np.ndarray) -> np.ndarray:
        """Values at grid indices ``k`` (n,) >= 0: (n, d)."""
        k = np.asarray(k, dtype=np.int64)
        need = int(k.max()) + 1 if k.size else 0
        while self._count < need:
            if self._count + _GM_BLOCK_STEPS > self._values.shape[0]:  # grow geometrically
                grown = np.empty((2 * self._values.shape[0], self._values.shape[1]))
                grown[: self._count] = self._values[: self._count]
                self._values = grown
            last = self._values[self._count - 1]
            kernel, lead = _gm_block_kernel(self._ratio)
            w = self._rng.standard_normal((_GM_BLOCK_STEPS, last.size)) * self._innovation
            block = lead * last + np.matmul(kernel, w.T[:, :, None])[:, :, 0].T
            self._values[self._count : self._count + _GM_BLOCK_STEPS] = block
            self._count += _GM_BLOCK_STEPS
        return self._values[k]


class Turbulence:
    """Seeded wind: mean wind plus a first-order Gauss-Markov gust per world axis.

    Each axis ``i`` is a stationary Gauss-Markov process of standard deviation ``sigma[i]`` and
    time constant ``tau[i] = length_scale[i] / airspeed`` (Dryden's longitudinal form: the gust
    field frozen in the air and swept past at the airspeed), discretised exactly on the grid
    ``t_k = k dt``::

        g[k + 1] = phi g[k] + sigma sqrt(1 - phi^2) w[k],   phi = exp(-dt / tau),

    with ``w`` standard normal and ``g[0] ~ N(0, sigma^2)``. Between grid points the velocity
    is interpolated linearly (the variance is slightly lower there; query grid times for
    statistics). Values are generated lazily in fixed blocks from a private stream seeded once
    from ``rng`` at construction, so they depend only on the seed, never on the query order or
    on later uses of ``rng``. Times before 0 take the value at 0.

    The defaults are light turbulence at about 50 m above ground: 1 m/s horizontal and
    0.5 m/s vertical gusts, 150 m horizontal and 50 m vertical length scales.

    Args:
        rng: the random stream (one seed is drawn from it).
        sigma_m_s: gust standard deviation, m/s: a number (all axes) or (3,) east, north, up.
        length_scale_m: turbulence length scale, metres (> 0): a number or (3,).
        airspeed_m_s: airspeed that sweeps the gust field past the vehicle, m/s (> 0).
        mean_wind_m_s: (3,) mean wind, world ENU m/s (the direction it blows *towards*).
        dt_s: grid step, seconds (> 0).
    """

    def __init__(
        self,
        rng: np.random.Generator,
        *,
        sigma_m_s: float | np.ndarray = (1.0, 1.0, 0.5),
        length_scale_m: float | np.ndarray = (150.0, 150.0, 50.0),
        airspeed_m_s: float = 10.0,
        mean_wind_m_s: np.ndarray = (0.0, 0.0, 0.0),
        dt_s: float = 0.05,
    ) -> None:
        if not isinstance(rng, np.random.Generator):
            raise FlightError(f"rng: need a numpy.random.Generator, got {type(rng).__name__}")
        self.sigma_m_s = _axis3("sigma_m_s", sigma_m_s, allow_zero=True)
        self.length_scale_m = _axis3("length_scale_m", length_scale_m, allow_zero=False)
        self.airspeed_m_s = _positive("airspeed_m_s", airspeed_m_s)
        self.mean_wind_m_s = _point("mean_wind_m_s", mean_wind_m_s, (3,)).copy()
        self.dt_s = _positive("dt_s", dt_s)
        self.tau_s = self.length_scale_m / self.airspeed_m_s
        stream = np.random.default_rng(rng.integers(0, 2**63 - 1, size=2))
        self._gusts = _GaussMarkovGrid(stream, self.sigma_m_s, self.tau_s, self.dt_s)

    @property
    def phi(self) -> np.ndarray:
        """(3,) one-step correlation ``exp(-dt / tau)`` per axis."""
        return self._gusts.phi

    def gust_m_s(self, time_s: float | np.ndarray) -> np.ndarray:
        """Gust velocity (without the mean wind): (3,) for a scalar time, (T, 3) for (T,)."""
        t = np.asarray(time_s, dtype=np.float64)
        if t.ndim > 1:
            raise FlightError(f"time_s: expected a scalar or shape (T,), got {t.shape}")
        if not np.all(np.isfinite(t)):
            raise FlightError(f"time_s: non-finite time in {np.atleast_1d(t).tolist()[:5]}")
        u = np.maximum(np.atleast_1d(t), 0.0) / self.dt_s
        k = np.floor(u).astype(np.int64)
        frac = (u - k)[:, None]
        both = self._gusts.at(np.concatenate([k, k + 1]))
        g = both[: k.size] * (1.0 - frac) + both[k.size :] * frac
        return g[0] if t.ndim == 0 else g

    def velocity_m_s(self, time_s: float | np.ndarray) -> np.ndarray:
        """Wind velocity, world ENU m/s: (3,) for a scalar time, (T, 3) for (T,) times."""
        return self.mean_wind_m_s + self.gust_m_s(time_s)
