"""What the vehicle believes: its navigation solution (GPS + AHRS/compass) and its covariance.

The paper's vehicles report their pose ``q_j`` with a covariance of its errors (section 3.1;
GPS and compass in the experiments). :class:`NavigationEstimator` turns the true pose of a
simulated vehicle (or sensor) into such a report.

Error convention, exactly ``fusion.geometry``'s: the error is ``(dt, dtheta)``, ``dt`` a
world-frame position error (m) and ``dtheta`` a world-frame rotation vector (rad), and the
truth is recovered from the estimate as::

    t_true = t_est + dt,   R_true = Exp(dtheta) R_est

so the estimate is ``t_est = t_true - dt``, ``R_est = Exp(-dtheta) R_true``, and the reported
6x6 covariance is that of ``(dt, dtheta)``. In ``fusion`` terms,
``Pose(R_est, t_est).perturbed(error)`` is the true pose.

Error model, per component ``i`` of ``(dt, dtheta)``::

    e_i(t) = b_i(t) + n_i(t)

* ``b`` a stationary first-order Gauss-Markov bias (standard deviation ``*_bias_sigma``, time
  constant ``*_bias_tau_s``), discretised exactly on the grid ``t_k = k dt_s`` and held at the
  nearest grid point (so its variance is exactly the stationary one at every time): GPS
  multipath/ionosphere/ephemeris errors, AHRS tilt and compass heading biases that wander over
  minutes;
* ``n`` white Gaussian noise (``*_noise_sigma``), independent at every distinct query time.

The reported covariance is the honest marginal one, ``diag(bias_sigma^2 + noise_sigma^2)``:
over independent samples the normalised estimation error squared has mean 6 (chi-square with
6 degrees of freedom). Consecutive reports are correlated through the biases (over the bias
time constants), which a fuser treating them as independent does not account for.

Attitude components are about the world east, north and up axes: with equal east and north
values (every model here) the tilt error has the same statistics whatever the heading, and the
up component is the compass (yaw) error.

A sensor rigidly mounted at a lever arm from the navigation reference sees a position error
that also depends on the attitude error; to keep the reported covariance honest, pass the
sensor's own true pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from scenes._validation import finite
from scenes.flight import _GaussMarkovGrid

_ROTATION_TOL = 1e-6  # largest |R^T R - I| accepted as a rotation
_SMALL_ANGLE_RAD = 1e-6  # series expansions below this angle
_NEAR_HALF_TURN_COS = -0.9  # so3_log takes the axis from the symmetric part below this cosine


class NavigationError(ValueError):
    """Invalid navigation model or input; the message names the field and the bad value."""


def _number(name: str, value: object) -> float:
    return finite(name, value, NavigationError)


def _sigma3(name: str, value: object) -> tuple[float, float, float]:
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise NavigationError(f"{name}: not a numeric array ({exc})") from exc
    if v.shape != (3,):
        raise NavigationError(f"{name}: expected shape (3,), got {v.shape}")
    bad = ~np.isfinite(v) | (v < 0.0)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise NavigationError(f"{name}[{i}]: must be finite and >= 0, got {v[i]!r}")
    return float(v[0]), float(v[1]), float(v[2])


def _array(name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise NavigationError(f"{name}: not a numeric array ({exc})") from exc
    if a.shape != shape:
        raise NavigationError(f"{name}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise NavigationError(f"{name}: non-finite value in {a.tolist()}")
    return a


def _skew(v: np.ndarray) -> np.ndarray:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _so3_exp(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a rotation vector (3,) in rad (Rodrigues)."""
    w = np.asarray(rotvec, dtype=np.float64)
    theta = float(np.linalg.norm(w))
    k = _skew(w)
    if theta < _SMALL_ANGLE_RAD:
        a, b = 1.0 - theta**2 / 6.0, 0.5 - theta**2 / 24.0
    else:
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / theta**2
    return np.eye(3) + a * k + b * (k @ k)


def _so3_log(rotation: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) in rad, angle in [0, pi], of a rotation matrix (3, 3).

    The angle is ``atan2(sin, cos)`` (accurate everywhere); near a half turn, where the
    antisymmetric part vanishes, the axis comes from the symmetric part
    ``(R + R^T) / 2 = cos I + (1 - cos) a a^T`` instead.
    """
    r = np.asarray(rotation, dtype=np.float64)
    w = 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])  # sin(th) a
    sin = float(np.linalg.norm(w))
    cos = 0.5 * (float(np.trace(r)) - 1.0)
    theta = math.atan2(sin, cos)
    if cos > _NEAR_HALF_TURN_COS:
        return w * (theta / sin) if sin > _SMALL_ANGLE_RAD**2 else w
    outer = (0.5 * (r + r.T) - cos * np.eye(3)) / (1.0 - cos)  # a a^T
    i = int(np.argmax(np.diag(outer)))
    axis = outer[:, i] / math.sqrt(outer[i, i])
    axis /= np.linalg.norm(axis)
    return theta * (axis if float(axis @ w) >= 0.0 else -axis)


def _deg3(a: float, b: float, c: float) -> tuple[float, float, float]:
    return math.radians(a), math.radians(b), math.radians(c)


@dataclass(frozen=True)
class NavigationErrorModel:
    """Statistics of a navigation solution's errors (module docstring for the model).

    Defaults: a consumer GPS receiver with barometric altitude aiding and a MEMS AHRS with a
    magnetic compass (MARVIN's class of equipment, see :data:`MARVIN_NAV`).

    Attributes:
        gps_noise_sigma_m: (3,) white position noise, east/north/up, metres.
        gps_bias_sigma_m: (3,) stationary std of the position bias, metres.
        gps_bias_tau_s: time constant of the position bias, seconds (> 0).
        attitude_noise_sigma_rad: (3,) white attitude noise about world east/north/up, rad.
        attitude_bias_sigma_rad: (3,) stationary std of the attitude bias, rad.
        attitude_bias_tau_s: time constant of the attitude bias, seconds (> 0).
    """

    gps_noise_sigma_m: tuple[float, float, float] = (1.0, 1.0, 2.0)
    gps_bias_sigma_m: tuple[float, float, float] = (2.0, 2.0, 3.0)
    gps_bias_tau_s: float = 300.0
    attitude_noise_sigma_rad: tuple[float, float, float] = _deg3(0.5, 0.5, 2.0)
    attitude_bias_sigma_rad: tuple[float, float, float] = _deg3(0.5, 0.5, 2.0)
    attitude_bias_tau_s: float = 60.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.endswith("_tau_s"):
                v = _number(f.name, value)
                if v <= 0.0:
                    raise NavigationError(f"{f.name}: must be finite and > 0, got {value!r}")
                object.__setattr__(self, f.name, v)
            else:
                object.__setattr__(self, f.name, _sigma3(f.name, value))

    @property
    def bias_sigma(self) -> np.ndarray:
        """(6,) stationary bias std of ``(dt, dtheta)``: metres, then radians."""
        return np.array(self.gps_bias_sigma_m + self.attitude_bias_sigma_rad)

    @property
    def noise_sigma(self) -> np.ndarray:
        """(6,) white-noise std of ``(dt, dtheta)``: metres, then radians."""
        return np.array(self.gps_noise_sigma_m + self.attitude_noise_sigma_rad)

    @property
    def covariance(self) -> np.ndarray:
        """(6, 6) marginal covariance of ``(dt, dtheta)`` (m^2, rad^2; diagonal)."""
        return np.diag(self.bias_sigma**2 + self.noise_sigma**2)

    def scaled(self, factor: float) -> NavigationErrorModel:
        """The model with every standard deviation times ``factor`` (>= 0); same time constants.

        ``scaled(3.0)`` is a degraded navigation solution, ``scaled(0.0)`` a perfect one.
        """
        k = _number("factor", factor)
        if k < 0.0:
            raise NavigationError(f"factor: must be finite and >= 0, got {factor!r}")
        return replace(
            self,
            gps_noise_sigma_m=tuple(k * v for v in self.gps_noise_sigma_m),
            gps_bias_sigma_m=tuple(k * v for v in self.gps_bias_sigma_m),
            attitude_noise_sigma_rad=tuple(k * v for v in self.attitude_noise_sigma_rad),
            attitude_bias_sigma_rad=tuple(k * v for v in self.attitude_bias_sigma_rad),
        )


# MARVIN (TU Berlin; Remuss et al., 2002, "based on mass market" components): assumed consumer
# GPS with baro-aided height and a MEMS AHRS with magnetic compass, i.e. the defaults:
# 1 m / 2 m white and 2 m / 3 m bias (300 s) position; 0.5 deg tilt and 2 deg yaw, white and
# bias (60 s).
MARVIN_NAV = NavigationErrorModel()

# HELIV (Ollero et al., 2003), the larger helicopter: assumed differential GPS and a better
# (tactical-grade) AHRS: 0.3 m / 0.5 m white and 0.5 m / 0.8 m bias position; 0.2 deg tilt and
# 0.5 deg yaw white, 0.3 deg tilt and 1 deg yaw bias.
HELIV_NAV = NavigationErrorModel(
    gps_noise_sigma_m=(0.3, 0.3, 0.5),
    gps_bias_sigma_m=(0.5, 0.5, 0.8),
    gps_bias_tau_s=300.0,
    attitude_noise_sigma_rad=_deg3(0.2, 0.2, 0.5),
    attitude_bias_sigma_rad=_deg3(0.3, 0.3, 1.0),
    attitude_bias_tau_s=60.0,
)


@dataclass(frozen=True)
class NavigationEstimate:
    """A navigation report.

    Attributes:
        time_s: time of the report, seconds.
        rotation: (3, 3) estimated body- (or sensor-) to-world rotation.
        position_m: (3,) estimated position, world ENU metres.
        covariance: (6, 6) covariance of ``(dt, dtheta)`` (m^2, rad^2), module docstring.
    """

    time_s: float
    rotation: np.ndarray
    position_m: np.ndarray
    covariance: np.ndarray


class NavigationEstimator:
    """Seeded navigation errors for one vehicle (module docstring).

    One seed is drawn from ``rng`` at construction; afterwards the errors are a function of
    that seed and the query time only (biases generated lazily on the fixed grid, white noise
    keyed by the exact time), whatever the order of the queries and whatever else uses
    ``rng``.

    Args:
        model: the error statistics.
        rng: the random stream.
        dt_s: bias grid step, seconds (> 0).
    """

    def __init__(
        self, model: NavigationErrorModel, rng: np.random.Generator, *, dt_s: float = 0.1
    ) -> None:
        if not isinstance(model, NavigationErrorModel):
            raise NavigationError(f"model: need a NavigationErrorModel, got {type(model).__name__}")
        if not isinstance(rng, np.random.Generator):
            raise NavigationError(f"rng: need a numpy.random.Generator, got {type(rng).__name__}")
        self.model = model
        self.dt_s = _number("dt_s", dt_s)
        if self.dt_s <= 0.0:
            raise NavigationError(f"dt_s: must be finite and > 0, got {dt_s!r}")
        self._seed = [int(v) for v in rng.integers(0, 2**63 - 1, size=2)]
        tau = np.array([model.gps_bias_tau_s] * 3 + [model.attitude_bias_tau_s] * 3)
        self._bias = _GaussMarkovGrid(
            np.random.default_rng([*self._seed, 0]), model.bias_sigma, tau, self.dt_s
        )
        self._noise_sigma = model.noise_sigma
        self._covariance = model.covariance

    @property
    def covariance(self) -> np.ndarray:
        """(6, 6) covariance of ``(dt, dtheta)`` reported with every estimate."""
        return self._covariance.copy()

    def error_at(self, time_s: float) -> np.ndarray:
        """The sampled error ``(dt_m, dtheta_rad)`` (6,) at a time >= 0 (ground truth)."""
        t = _number("time_s", time_s)
        if t < 0.0:
            raise NavigationError(f"time_s: must be >= 0, got {time_s!r}")
        k = math.floor(t / self.dt_s + 0.5)
        bits = int(np.float64(t).view(np.uint64))
        white = np.random.default_rng([*self._seed, 1, bits]).standard_normal(6)
        return self._bias.at(np.array([k]))[0] + self._noise_sigma * white

    def estimate(
        self, time_s: float, true_rotation: np.ndarray, true_position_m: np.ndarray
    ) -> NavigationEstimate:
        """What the vehicle believes at ``time_s`` given its true pose.

        Args:
            time_s: seconds, >= 0.
            true_rotation: (3, 3) true body- (or sensor-) to-world rotation.
            true_position_m: (3,) true position, world ENU metres.

        Returns:
            ``t_est = t_true - dt``, ``R_est = Exp(-dtheta) R_true`` with ``(dt, dtheta)``
            :meth:`error_at` ``(time_s)``, and :attr:`covariance`.
        """
        r = _array("true_rotation", true_rotation, (3, 3))
        ortho = float(np.max(np.abs(r.T @ r - np.eye(3))))
        if ortho > _ROTATION_TOL or np.linalg.det(r) < 0.0:
            raise NavigationError(
                f"true_rotation: not a proper rotation (|R^T R - I| = {ortho:.3g}, "
                f"det = {np.linalg.det(r):.3g})"
            )
        t_true = _array("true_position_m", true_position_m, (3,))
        err = self.error_at(time_s)
        return NavigationEstimate(
            time_s=float(time_s),
            rotation=_so3_exp(-err[3:]) @ r,
            position_m=t_true - err[:3],
            covariance=self.covariance,
        )
