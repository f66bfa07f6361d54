"""Rigid poses and their uncertainty.

Frames and conventions (used throughout ``fusion``):

* World frame: east-north-up (ENU), metres.
* A sensor frame follows OpenCV: ``+z`` is the boresight / optical axis, ``+x`` to the right of
  the image, ``+y`` down the image. A camera or fire sensor pose ``(R, t)`` gives the sensor
  orientation ``R`` (sensor-to-world rotation, columns are the sensor axes in world
  coordinates) and its position ``t`` (world metres). The paper's eq. (14) extrinsics are then
  ``[R^T | -R^T t]``.
* Pose uncertainty is a 6x6 covariance of ``(dt, dtheta)``: ``dt`` a world-frame position
  error (m) and ``dtheta`` a world-frame rotation vector (rad), so that the true pose is
  ``R_true = Exp(dtheta) R``, ``t_true = t + dt``. World-frame attitude errors match what a
  GPS/compass/IMU solution reports (the yaw error is about the world up axis).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fusion._validation import covariance, finite_array
from fusion.errors import FusionInputError


def skew(v: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrices of vectors: (..., 3) -> (..., 3, 3), ``skew(a) b = a x b``."""
    v = np.asarray(v, dtype=np.float64)
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def so3_exp(rotvec: np.ndarray) -> np.ndarray:
    """Rodrigues' formula for rotation vectors: (..., 3) rad -> (..., 3, 3) rotation matrices."""
    w = np.asarray(rotvec, dtype=np.float64)
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    k = skew(w)
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    return np.eye(3) + a * k + b * (k @ k)


def rotation_from_euler_zyx(yaw_rad: float, pitch_rad: float, roll_rad: float) -> np.ndarray:
    """Body-to-world rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` (aerospace z-y-x order)."""
    cz, sz = np.cos(yaw_rad), np.sin(yaw_rad)
    cy, sy = np.cos(pitch_rad), np.sin(pitch_rad)
    cx, sx = np.cos(roll_rad), np.sin(roll_rad)
    rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    return rz @ ry @ rx


def look_at(
    position_m: np.ndarray, target_m: np.ndarray, up: np.ndarray | None = None
) -> np.ndarray:
    """Sensor-to-world rotation of a sensor at ``position_m`` whose boresight hits ``target_m``.

    The image ``+x`` axis is horizontal (perpendicular to ``up``, default world ``+z``) and the
    image ``+y`` axis points down, as in OpenCV.
    """
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=np.float64)
    z = np.asarray(target_m, dtype=np.float64) - np.asarray(position_m, dtype=np.float64)
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:  # looking straight along `up`: pick world +x as image right
        x = np.cross(z, np.array([0.0, 1.0, 0.0]))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


@dataclass(frozen=True)
class Pose:
    """A sensor pose in the world frame.

    Attributes:
        rotation: (3, 3) float64 sensor-to-world rotation (orthonormal, det +1).
        position_m: (3,) float64 sensor position, world ENU metres.
    """

    rotation: np.ndarray
    position_m: np.ndarray

    def __post_init__(self) -> None:
        r = finite_array("pose.rotation", self.rotation, (3, 3))
        t = finite_array("pose.position_m", self.position_m, (3,))
        ortho = float(np.max(np.abs(r.T @ r - np.eye(3))))
        if ortho > 1e-6 or np.linalg.det(r) < 0.0:
            raise FusionInputError(
                f"pose.rotation: not a proper rotation (|R^T R - I| = {ortho:.3g}, "
                f"det = {np.linalg.det(r):.3g})"
            )
        object.__setattr__(self, "rotation", r)
        object.__setattr__(self, "position_m", t)

    def world_to_sensor(self, xyz_m: np.ndarray) -> np.ndarray:
        """Transform world points (N, 3) into the sensor frame (N, 3): eq. (14)'s ``[R|t] x``."""
        return (np.asarray(xyz_m, dtype=np.float64) - self.position_m) @ self.rotation

    def perturbed(self, delta: np.ndarray) -> Pose:
        """The pose displaced by a 6-vector ``(dt_m, dtheta_rad)`` (module docstring)."""
        d = np.asarray(delta, dtype=np.float64)
        return Pose(so3_exp(d[3:]) @ self.rotation, self.position_m + d[:3])


def pose_covariance(value: object, name: str = "pose_covariance") -> np.ndarray:
    """Validate a 6x6 pose covariance (position m^2, attitude rad^2); returns float64."""
    return covariance(name, value, 6)


def sample_poses(pose: Pose, cov: np.ndarray, n: int, rng: np.random.Generator) -> list[Pose]:
    """Draw ``n`` poses from ``N(pose, cov)`` for eq. (7)'s sampling of ``q_j``.

    Args:
        pose: the estimated pose.
        cov: (6, 6) pose covariance (see module docstring).
        n: number of samples, >= 1.
        rng: the random stream (never global state).
    """
    cov = pose_covariance(cov)
    deltas = rng.multivariate_normal(np.zeros(6), cov, size=n, method="eigh")
    return [pose.perturbed(d) for d in deltas]


def range_disc_bounds(
    positions_m: np.ndarray, max_range_m: float, z_range_m: tuple[float, float]
) -> tuple[float, float, float, float] | None:
    """XY box of the points within ``max_range_m`` of any position and inside a z slab.

    Positions: (P, 3) world metres. None when every ball misses the slab.
    """
    z_lo, z_hi = z_range_m
    z0 = positions_m[:, 2]
    gap = np.maximum(np.maximum(z_lo - z0, z0 - z_hi), 0.0)
    reach = max_range_m**2 - gap**2
    ok = reach > 0.0
    if not np.any(ok):
        return None
    rho = np.sqrt(reach[ok])
    xy = positions_m[ok, :2]
    return (
        float((xy[:, 0] - rho).min()),
        float((xy[:, 0] + rho).max()),
        float((xy[:, 1] - rho).min()),
        float((xy[:, 1] + rho).max()),
    )


def union_bounds(
    a: tuple[float, float, float, float] | None, b: tuple[float, float, float, float] | None
) -> tuple[float, float, float, float] | None:
    """The smallest box containing two ``(x_min, x_max, y_min, y_max)`` boxes (None = empty)."""
    if a is None or b is None:
        return a if b is None else b
    return min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3])


def rays_slab_bounds(
    poses: Sequence[Pose],
    dirs_sensor: np.ndarray,
    max_range_m: float,
    z_range_m: tuple[float, float],
) -> tuple[float, float, float, float] | None:
    """XY bounds of a field of view (a fan of rays from each pose) within a z slab and a range.

    The field of view is convex, so within the slab its extent is spanned by the rays' slab
    segments as long as every ray leaves the slab within the range. When some ray does not (it
    is cut by the range sphere, or misses the slab: the horizon is in view), the far edge is
    the range sphere between the rays, and the box of the range disc within the slab is added
    (conservative; callers test cells individually).
    """
    z_lo, z_hi = z_range_m
    pts = []
    clipped = False
    for pose in poses:
        d = dirs_sensor @ pose.rotation.T  # world directions (M, 3)
        z0 = pose.position_m[2]
        dz = d[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            s_a = (z_lo - z0) / dz
            s_b = (z_hi - z0) / dz
        s_in = np.where(
            dz != 0.0, np.minimum(s_a, s_b), np.where(z_lo <= z0 <= z_hi, -np.inf, np.inf)
        )
        s_out = np.where(
            dz != 0.0, np.maximum(s_a, s_b), np.where(z_lo <= z0 <= z_hi, np.inf, -np.inf)
        )
        clipped |= bool(np.any((s_out > max_range_m) | (s_out < 0.0)))
        s0 = np.maximum(s_in, 0.0)
        s1 = np.minimum(s_out, max_range_m)
        ok = s0 <= s1
        if np.any(ok):
            for s in (s0[ok], s1[ok]):
                pts.append(pose.position_m[:2] + s[:, None] * d[ok, :2])
    if not pts:
        return None
    allp = np.concatenate(pts)
    box = (
        float(allp[:, 0].min()),
        float(allp[:, 0].max()),
        float(allp[:, 1].min()),
        float(allp[:, 1].max()),
    )
    if clipped:
        positions = np.array([p.position_m for p in poses])
        box = union_bounds(box, range_disc_bounds(positions, max_range_m, z_range_m))
    return box
