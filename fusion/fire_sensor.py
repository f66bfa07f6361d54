"""Likelihood of the binary fire-sensor reading, paper section 3.2, eqs. (7)-(13).

The sensor (MARVIN's UV photodetector, thresholded) says "fire in my field of view" or not.
Its field of view has a horizontal and a vertical aperture and a maximum range. For a cell at
``x_i`` seen from the sensor pose ``q_j`` at distance ``d``, horizontal angle ``theta`` and
vertical angle ``alpha`` from the boresight (Fig. 3), a confidence

    c = (1 - |theta / theta_half|^(2k)) * (1 - |alpha / alpha_half|^(2k)) * (1 - (d^2/r^2)^k)

(clipped to [0, 1], and 0 behind the sensor) falls from 1 on the boresight at short range to 0
at the edges of the field of view and at the maximum range (``k = taper_exponent``). The
weighting functions of eqs. (8)-(9) are

    w_D = (1 - c) (P_D - P_edge),   w_F = (1 - c) (P_F - P_edge),

so ``P_D(x) = P_D - w_D`` and ``P_F(x) = P_F - w_F`` (eqs. 8-9) both move to the common value
``P_edge`` at the edge of the field of view and beyond, where the reading says nothing about the
cell (its log likelihood ratio is exactly 0 and the cell is left bit-identical). By default
``P_edge = P_F``: a cell out of view does not influence the reading, so a detection is then
as likely with or without fire there, namely the sensor's false-alarm rate; ``w_F`` is then 0.
A smaller ``P_edge`` makes both curves decrease, as drawn in the paper's Fig. 4.

A detection uses eqs. (10)-(11), a miss eqs. (12)-(13). Pose uncertainty is handled by eq. (7)
evaluated with samples ``q_j ~ N(q, Sigma)``: the likelihoods (not their ratio) are averaged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from fusion._detection import TABLE_1_EPSILON, tapered_probabilities, validate_detector
from fusion._validation import positive
from fusion.errors import FusionInputError
from fusion.geometry import Pose, pose_covariance, rays_slab_bounds, sample_poses
from fusion.logodds import LOGODDS_DTYPE, LogOddsIncrement

_WINDOW_RAYS = 9  # rays per aperture axis used to bound the footprint


@dataclass(frozen=True)
class FireSensorModel:
    """Calibration and geometry of a fire sensor (defaults: the paper's Table 1).

    Attributes:
        p_d: detection probability ``P_D`` at the centre of the field of view.
        p_f: false-positive probability ``P_F``.
        h_aperture_deg: full horizontal aperture, degrees, in (0, 180).
        v_aperture_deg: full vertical aperture, degrees, in (0, 180).
        max_range_m: maximum range, metres.
        p_edge: value where ``P_D(x)`` and ``P_F(x)`` meet; None means ``p_f``.
        taper_exponent: ``k`` of the confidence taper (module docstring), > 0.
        epsilon: ``P_D(x)`` and ``P_F(x)`` are clipped to ``[epsilon, 1 - epsilon]`` so that
            a perfect sensor (``P_D = 1`` or ``P_F = 0``) yields large but finite ratios; the
            default is the resolution of Table 1 (whole per cent: a printed 100 % allows a
            miss rate up to 0.5 %; see :mod:`fusion.camera`).
    """

    p_d: float = 0.95
    p_f: float = 0.05
    h_aperture_deg: float = 40.0
    v_aperture_deg: float = 40.0
    max_range_m: float = 60.0
    p_edge: float | None = None
    taper_exponent: float = 2.0
    epsilon: float = TABLE_1_EPSILON

    def __post_init__(self) -> None:
        validate_detector(
            "fire_sensor", self.p_d, self.p_f, self.p_edge, self.taper_exponent, self.epsilon
        )
        for name in ("h_aperture_deg", "v_aperture_deg"):
            v = positive(f"fire_sensor.{name}", getattr(self, name))
            if v >= 180.0:
                raise FusionInputError(f"fire_sensor.{name}: {v} must be < 180 degrees")
        positive("fire_sensor.max_range_m", self.max_range_m)

    @property
    def edge_probability(self) -> float:
        """``P_edge`` (module docstring)."""
        return self.p_f if self.p_edge is None else self.p_edge


def confidence(model: FireSensorModel, xyz_sensor: np.ndarray) -> np.ndarray:
    """Confidence ``c`` in [0, 1] of cells given in the sensor frame: (N, 3) -> (N,)."""
    return _confidence_xyz(model, xyz_sensor[:, 0], xyz_sensor[:, 1], xyz_sensor[:, 2])


def _confidence_xyz(
    model: FireSensorModel, x: np.ndarray, y: np.ndarray, z: np.ndarray
) -> np.ndarray:
    """:func:`confidence` on separate sensor-frame coordinate arrays of any (equal) shape."""
    k = model.taper_exponent
    ahead = z > 0.0
    inv_z = 1.0 / np.where(ahead, z, 1.0)
    theta = np.arctan(np.abs(x) * inv_z) * (1.0 / math.radians(0.5 * model.h_aperture_deg))
    alpha = np.arctan(np.abs(y) * inv_z) * (1.0 / math.radians(0.5 * model.v_aperture_deg))
    d2 = (x * x + y * y + z * z) * (1.0 / model.max_range_m**2)
    c = np.maximum(1.0 - (theta * theta) ** k, 0.0)
    c *= np.maximum(1.0 - (alpha * alpha) ** k, 0.0)
    c *= np.maximum(1.0 - d2**k, 0.0)
    return np.where(ahead, c, 0.0)


def detection_probabilities(model: FireSensorModel, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``P_D(x)`` and ``P_F(x)`` of eqs. (8)-(9) from the confidence ``c`` (same shape)."""
    return tapered_probabilities(model.p_d, model.p_f, model.edge_probability, c, model.epsilon)


def _log_ratio_from_confidences(
    model: FireSensorModel, confidences: Sequence[np.ndarray], detected: bool
) -> np.ndarray:
    """Eqs. (7), (10)-(13): log ratio from the confidence of each pose sample (same shapes)."""
    like_h = np.zeros_like(confidences[0])
    like_nh = np.zeros_like(confidences[0])
    for c in confidences:
        p_d, p_f = detection_probabilities(model, c)
        if detected:
            like_h += p_d  # eq. (10)
            like_nh += p_f  # eq. (11)
        else:
            like_h += 1.0 - p_d  # eq. (12)
            like_nh += 1.0 - p_f  # eq. (13)
    # eq. (7) by samples: the 1/n of both averages cancels in the ratio.
    return np.log(like_h) - np.log(like_nh)


def fire_sensor_log_ratio(
    model: FireSensorModel, xyz_m: np.ndarray, poses: Sequence[Pose], detected: bool
) -> np.ndarray:
    """Log likelihood ratio ``log p(S|h_i) - log p(S|~h_i)`` of cells (eqs. 7, 10-13).

    Args:
        model: sensor calibration and geometry.
        xyz_m: (N, 3) cell centres, world metres.
        poses: one pose (no uncertainty) or samples ``q_j`` of eq. (7).
        detected: the binary reading.

    Returns:
        (N,) float64 log ratios; exactly 0 for cells outside the field of view of every pose.
    """
    confs = [confidence(model, pose.world_to_sensor(xyz_m)) for pose in poses]
    return _log_ratio_from_confidences(model, confs, detected)


@lru_cache(maxsize=64)
def _fan_directions(h_aperture_deg: float, v_aperture_deg: float) -> np.ndarray:
    """Unit sensor-frame directions of a fan of rays spanning the apertures: (M, 3)."""
    th = math.radians(0.5 * h_aperture_deg)
    tv = math.radians(0.5 * v_aperture_deg)
    a, b = np.meshgrid(
        np.tan(np.linspace(-th, th, _WINDOW_RAYS)), np.tan(np.linspace(-tv, tv, _WINDOW_RAYS))
    )
    dirs = np.stack([a.ravel(), b.ravel(), np.ones(a.size)], axis=1)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    dirs.setflags(write=False)
    return dirs


def footprint_bounds(
    model: FireSensorModel, poses: Sequence[Pose], z_range_m: tuple[float, float]
) -> tuple[float, float, float, float] | None:
    """World ``(x_min, x_max, y_min, y_max)`` bounding the field of view within a height slab.

    The field of view (apertures and range) intersected with the slab ``z_min <= z <= z_max``
    of the terrain is convex; its extent is taken over a fan of rays, plus the range disc when
    the range cuts a ray (:func:`fusion.geometry.rays_slab_bounds`). Returns None when the field
    of view misses the slab.
    """
    dirs = _fan_directions(model.h_aperture_deg, model.v_aperture_deg)
    return rays_slab_bounds(poses, dirs, model.max_range_m, z_range_m)


@dataclass(frozen=True, eq=False)
class FireSensorReading:
    """One preprocessed fire-sensor reading.

    Attributes:
        time_s: time stamp, seconds (grid clock).
        detected: the thresholded binary output.
        pose: sensor pose estimate (boresight = sensor ``+z``).
        model: calibration and geometry.
        pose_covariance: optional (6, 6) covariance of the pose (see :mod:`fusion.geometry`).
        pose_samples: number of samples of eq. (7); 0 neglects the uncertainty, as the paper
            does for MARVIN.
        source: label carried into the increment.
    """

    time_s: float
    detected: bool
    pose: Pose
    model: FireSensorModel = FireSensorModel()
    pose_covariance: np.ndarray | None = None
    pose_samples: int = 0
    source: str = "fire_sensor"

    def __post_init__(self) -> None:
        if not isinstance(self.pose, Pose):
            raise FusionInputError(f"fire_sensor.pose: expected a Pose, got {type(self.pose)}")
        if not isinstance(self.detected, bool | np.bool_):
            raise FusionInputError(f"fire_sensor.detected: expected a bool, got {self.detected!r}")
        if self.pose_covariance is not None:
            object.__setattr__(
                self,
                "pose_covariance",
                pose_covariance(self.pose_covariance, "fire_sensor.pose_covariance"),
            )
        if (
            isinstance(self.pose_samples, bool)
            or not isinstance(self.pose_samples, int | np.integer)
            or self.pose_samples < 0
        ):
            raise FusionInputError(
                f"fire_sensor.pose_samples: must be an integer >= 0, got {self.pose_samples!r}"
            )
        if self.pose_samples > 0 and self.pose_covariance is None:
            raise FusionInputError("fire_sensor.pose_samples > 0 needs a pose_covariance")

    def poses(self, rng: np.random.Generator | None) -> list[Pose]:
        """The pose, or ``pose_samples`` samples of it (eq. 7) drawn from ``rng``."""
        if self.pose_samples == 0:
            return [self.pose]
        if rng is None:
            raise FusionInputError("fire_sensor.pose_samples > 0 needs an rng (explicit seed)")
        assert self.pose_covariance is not None
        return sample_poses(self.pose, self.pose_covariance, self.pose_samples, rng)

    def increment(self, geometry, rng: np.random.Generator | None = None) -> LogOddsIncrement:
        """Log likelihood ratio over the cells in the field of view (a window of the grid)."""
        poses = self.poses(rng)
        return fire_sensor_increment(
            self.model, geometry, poses, bool(self.detected), self.time_s, self.source
        )


def fire_sensor_increment(
    model: FireSensorModel,
    geometry,
    poses: Sequence[Pose],
    detected: bool,
    time_s: float,
    source: str = "fire_sensor",
) -> LogOddsIncrement:
    """Evaluate :func:`fire_sensor_log_ratio` on the window of cells that can be in view.

    Cost follows the footprint, not the grid: only the window bounding the field of view within
    the terrain's height range is evaluated.
    """
    bounds = footprint_bounds(model, poses, geometry.elevation_range_m)
    window = None if bounds is None else geometry.window_from_xy_bounds(*bounds)
    if window is None:
        return LogOddsIncrement.empty(time_s, source)
    rows, cols = window
    res, (x0, y0) = geometry.resolution_m, geometry.origin_m
    xs = x0 + (np.arange(cols.start, cols.stop) + 0.5) * res  # (w,)
    ys = y0 + (np.arange(rows.start, rows.stop) + 0.5) * res  # (h,)
    zs = geometry.elevation_m[rows, cols]  # (h, w)
    confs = []
    for pose in poses:
        r, t = pose.rotation, pose.position_m
        dx, dy, dz = (xs - t[0])[None, :], (ys - t[1])[:, None], zs - t[2]
        # sensor frame: component a is (column a of R) . (x - t), evaluated separably
        sx, sy, sz = (r[0, a] * dx + r[1, a] * dy + r[2, a] * dz for a in range(3))
        confs.append(_confidence_xyz(model, sx, sy, sz))
    ratio = _log_ratio_from_confidences(model, confs, detected)
    return LogOddsIncrement(time_s, rows.start, cols.start, ratio.astype(LOGODDS_DTYPE), source)
