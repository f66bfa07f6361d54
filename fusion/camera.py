"""Likelihood of a segmented camera image, paper section 3.3, eqs. (14)-(15).

A camera (IR or visual) delivers a binary image in which true pixels were segmented as fire.
Each cell centre ``x_i`` projects through the pinhole model of eq. (14),
``s m = A [R | t] x``, with intrinsics ``A = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` (pixel
centres at integer coordinates, OpenCV's convention). The pose estimate ``q_j`` comes with a
6x6 covariance and the cell has an extent (uniform over its square, following the terrain slope,
plus the DEM error); both are propagated with the Unscented Transform
(:mod:`fusion.unscented`) to a Gaussian ``N(mu_i, Sigma_i)`` on the pixel ``m_{j,i}``. Eq. (15)
then sums ``p(s | m) p(m)`` over that Gaussian; with ``f_i`` the Gaussian-weighted fire fraction
(:mod:`fusion.image_expectation`):

    p(S | h_i)  = P_D(d) f_i + (1 - P_D(d)) (1 - f_i)     (eq. 10 on fire pixels, 12 elsewhere)
    p(S | ~h_i) = P_F(d) f_i + (1 - P_F(d)) (1 - f_i)     (eqs. 11 and 13)

For cameras the weighting functions of eqs. (8)-(9) depend on the distance ``d`` only:
``P_D(d) = P_edge + c(d) (P_D - P_edge)`` with ``c(d) = 1 - (d / range)^(2k)`` clipped to
[0, 1], and likewise for ``P_F`` (``P_edge`` defaults to ``P_F``, see :mod:`fusion.fire_sensor`).

**P_D = 100 % (the IR camera of Table 1).** With ``P_D(d) = 1`` a single pixel segmented as
background would give ``p(S | h_i) = 0`` and rule fire out for ever, whatever later evidence
says. ``P_D(d)`` and ``P_F(d)`` are therefore clipped to ``[epsilon, 1 - epsilon]``
(``epsilon = 1e-3`` by default): one confident miss then lowers the log-odds by about
``log(epsilon / (1 - P_F))`` (-6.8 for IR), a large but finite step, and the grid's clamp bounds
the result.

Cells are left unchanged (log ratio exactly 0) when their nominal projection falls outside the
image, when they are closer than ``near_m`` or behind the camera for any sigma point, beyond the
range, or marked not visible by the caller (a per-cell visibility mask, or a depth image: a
cell deeper than the depth at its pixel plus a tolerance is occluded).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusion._validation import finite_array, positive, probability
from fusion.errors import FusionInputError
from fusion.geometry import Pose, pose_covariance, rays_slab_bounds, so3_exp
from fusion.image_expectation import GaussianImageExpectation
from fusion.logodds import LOGODDS_DTYPE, LogOddsIncrement
from fusion.unscented import psd_sqrt

_UT_DIM = 9  # 6 pose + 3 cell-position components
_WINDOW_RAYS = 9  # rays per image axis used to bound the footprint


@dataclass(frozen=True)
class PinholeCamera:
    """Pinhole intrinsics ``A`` of eq. (14) and the image size.

    Attributes:
        fx: focal length along x, pixels.
        fy: focal length along y, pixels.
        cx: principal point x, pixels (pixel centres at integers).
        cy: principal point y, pixels.
        width: image width, pixels.
        height: image height, pixels.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        for name in ("fx", "fy"):
            positive(f"camera.{name}", getattr(self, name))
        for name in ("cx", "cy"):
            finite_array(f"camera.{name}", getattr(self, name), ())
        for name in ("width", "height"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise FusionInputError(f"camera.{name}: must be a positive integer, got {v!r}")

    @staticmethod
    def from_fov(width: int, height: int, hfov_deg: float) -> PinholeCamera:
        """Square-pixel camera with a horizontal field of view, principal point at the centre."""
        f = 0.5 * width / np.tan(np.radians(0.5 * positive("camera.hfov_deg", hfov_deg)))
        return PinholeCamera(f, f, 0.5 * (width - 1), 0.5 * (height - 1), width, height)

    @property
    def matrix(self) -> np.ndarray:
        """The (3, 3) calibration matrix ``A``."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def project(self, xyz_camera: np.ndarray) -> np.ndarray:
        """Pixels of camera-frame points: (..., 3) -> (..., 2) (eq. 14 after the extrinsics)."""
        p = np.asarray(xyz_camera, dtype=np.float64)
        z = p[..., 2]
        return np.stack([self.fx * p[..., 0] / z + self.cx, self.fy * p[..., 1] / z + self.cy], -1)

    def inside(self, uv: np.ndarray) -> np.ndarray:
        """Whether pixel coordinates (..., 2) fall on the image (pixel squares around centres)."""
        u, v = uv[..., 0], uv[..., 1]
        return (u >= -0.5) & (u < self.width - 0.5) & (v >= -0.5) & (v < self.height - 0.5)


def project_points(
    camera: PinholeCamera, pose: Pose, xyz_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (14): pixels (N, 2) and depths along the optical axis (N,) of world points (N, 3)."""
    pc = pose.world_to_sensor(xyz_m)
    return camera.project(pc), pc[:, 2]


@dataclass(frozen=True)
class CameraSensorModel:
    """Segmentation performance of a camera chain (defaults: visual camera of Table 1).

    Attributes:
        p_d: pixel-level detection probability ``P_D`` at short range.
        p_f: false-positive probability ``P_F``.
        range_m: distance at which the image stops saying anything (``c(d) = 0``), metres.
        p_edge: value where ``P_D(d)`` and ``P_F(d)`` meet; None means ``p_f``.
        taper_exponent: ``k`` of ``c(d) = 1 - (d / range)^(2k)``.
        epsilon: clip of ``P_D(d)``, ``P_F(d)`` to ``[epsilon, 1 - epsilon]`` (module docstring).
        near_m: cells closer than this to the camera (along the axis) are not updated.
    """

    p_d: float = 0.90
    p_f: float = 0.03
    range_m: float = 500.0
    p_edge: float | None = None
    taper_exponent: float = 2.0
    epsilon: float = 1e-3
    near_m: float = 0.5

    def __post_init__(self) -> None:
        probability("camera_model.p_d", self.p_d)
        probability("camera_model.p_f", self.p_f)
        if self.p_edge is not None:
            probability("camera_model.p_edge", self.p_edge)
        positive("camera_model.range_m", self.range_m)
        positive("camera_model.taper_exponent", self.taper_exponent)
        eps = positive("camera_model.epsilon", self.epsilon)
        if eps >= 0.5:
            raise FusionInputError(f"camera_model.epsilon: {eps} must be < 0.5")
        positive("camera_model.near_m", self.near_m)

    def detection_probabilities(self, distance_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``P_D(d)`` and ``P_F(d)`` (eqs. 8-9 with distance-only weights), clipped."""
        pe = self.p_f if self.p_edge is None else self.p_edge
        d2 = (np.asarray(distance_m, dtype=np.float64) / self.range_m) ** 2
        c = np.clip(1.0 - d2**self.taper_exponent, 0.0, 1.0)
        lo, hi = self.epsilon, 1.0 - self.epsilon
        return np.clip(pe + c * (self.p_d - pe), lo, hi), np.clip(pe + c * (self.p_f - pe), lo, hi)


#: Table 1 of the paper: IR segmentation.
IR_CAMERA = CameraSensorModel(p_d=1.0, p_f=0.10)
#: Table 1 of the paper: visual segmentation.
VISUAL_CAMERA = CameraSensorModel(p_d=0.90, p_f=0.03)


def camera_log_ratio(
    model: CameraSensorModel, fire_fraction: np.ndarray, distance_m: np.ndarray
) -> np.ndarray:
    """Eq. (15) log likelihood ratio from the Gaussian-weighted fire fraction ``f`` (N,)."""
    p_d, p_f = model.detection_probabilities(distance_m)
    f = np.asarray(fire_fraction, dtype=np.float64)
    like_h = p_d * f + (1.0 - p_d) * (1.0 - f)
    like_nh = p_f * f + (1.0 - p_f) * (1.0 - f)
    return np.log(like_h) - np.log(like_nh)


def cell_extent_sqrt(
    resolution_m: float, gradient_x: np.ndarray, gradient_y: np.ndarray, elevation_sigma_m: float
) -> np.ndarray:
    """Square roots ``L`` (N, 3, 3) of the cells' position covariances, ``L L^T = C``.

    A point uniform over the cell square (variance ``res^2 / 12`` per axis) on the local terrain
    plane ``z = z_i + g . dxy``, plus an independent DEM error: the closed-form Cholesky factor is
    ``[[s, 0, 0], [0, s, 0], [gx s, gy s, sigma_z]]`` with ``s = res / sqrt(12)``.
    """
    s = resolution_m / np.sqrt(12.0)
    n = gradient_x.shape[0]
    out = np.zeros((n, 3, 3))
    out[:, 0, 0] = s
    out[:, 1, 1] = s
    out[:, 2, 0] = gradient_x * s
    out[:, 2, 1] = gradient_y * s
    out[:, 2, 2] = elevation_sigma_m
    return out


def unscented_pixel_gaussians(
    camera: PinholeCamera,
    pose: Pose,
    pose_cov: np.ndarray,
    xyz_m: np.ndarray,
    cell_sqrt: np.ndarray,
    kappa: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Propagate pose and cell uncertainty to pixel Gaussians with the UT (section 3.3).

    The 9-dimensional state (pose error, cell offset) has a block-diagonal covariance, so its
    ``2 * 9 + 1`` sigma points are the nominal point, 12 perturbed poses shared by all cells,
    and 6 per-cell offsets seen from the nominal pose.

    Args:
        camera: intrinsics.
        pose: camera pose estimate.
        pose_cov: (6, 6) pose covariance (see :mod:`fusion.geometry`).
        xyz_m: (N, 3) cell centres, world metres.
        cell_sqrt: (N, 3, 3) square roots of the cell covariances (:func:`cell_extent_sqrt`).
        kappa: UT parameter, None for ``3 - 9``.

    Returns:
        ``(mean, cov, depth_min)``: (N, 2) pixel means, (N, 2, 2) pixel covariances (px^2) and
        (N,) the smallest camera-frame depth over the sigma points (m).
    """
    n = _UT_DIM
    k = 3.0 - n if kappa is None else float(kappa)
    scale = np.sqrt(n + k)
    w0, wi = k / (n + k), 0.5 / (n + k)
    m = xyz_m.shape[0]
    s_pose = psd_sqrt(pose_cov) * scale  # columns: sigma offsets (dt, dtheta)
    deltas = np.concatenate([np.zeros((1, 6)), s_pose.T, -s_pose.T])  # (13, 6), nominal first
    rots = so3_exp(deltas[:, 3:]) @ pose.rotation  # (13, 3, 3) sensor-to-world rotations
    pos = pose.position_m + deltas[:, :3]
    # Camera-frame coordinates R_s^T (x - t_s) of all cells for the 13 poses, one GEMM per axis:
    # component a of R_s^T x is (column a of R_s) . x.
    xt = np.ascontiguousarray(xyz_m.T)  # (3, N)
    offs = np.einsum("sja,sj->sa", rots, pos)  # (13, 3): R_s^T t_s
    comp = [rots[:, :, a] @ xt - offs[:, a, None] for a in range(3)]  # 3 x (13, N)
    # Cell-extent sigma points seen from the nominal pose: +-scale * R^T L[:, c] (3 columns).
    cols = (cell_sqrt.transpose(0, 2, 1).reshape(m * 3, 3) @ pose.rotation).reshape(m, 3, 3)
    cols *= scale
    xyz_sig = []
    for a in range(3):
        c = cols[:, :, a].T  # (3 columns, N)
        xyz_sig.append(np.concatenate([comp[a], comp[a][0] + c, comp[a][0] - c]))  # (19, N)
    x, y, z = xyz_sig
    depth_min = z.min(axis=0)
    iz = 1.0 / np.where(z > 0.0, z, 1.0)
    a_u = x * iz
    a_v = y * iz
    w = np.full(2 * n + 1, wi)
    w[0] = w0
    mu_a, mu_b = w @ a_u, w @ a_v
    a_u -= mu_a
    a_v -= mu_b
    cuu = w @ (a_u * a_u) * camera.fx**2
    cvv = w @ (a_v * a_v) * camera.fy**2
    cuv = w @ (a_u * a_v) * (camera.fx * camera.fy)
    mu_u = camera.fx * mu_a + camera.cx
    mu_v = camera.fy * mu_b + camera.cy
    cov = np.empty((m, 2, 2))
    cov[:, 0, 0], cov[:, 1, 1] = cuu, cvv
    cov[:, 0, 1] = cov[:, 1, 0] = cuv
    # A negative centre weight (kappa < 0) can make the estimate slightly indefinite.
    cov = _floor_eigen(cov, 1e-9)
    return np.stack([mu_u, mu_v], axis=-1), cov, depth_min


def _floor_eigen(cov: np.ndarray, floor: float) -> np.ndarray:
    a, b, c = cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 1]
    tr, rad = 0.5 * (a + c), np.sqrt(0.25 * (a - c) ** 2 + b * b)
    if np.all(tr - rad >= floor):
        return cov
    lam1, lam2 = np.maximum(tr + rad, floor), np.maximum(tr - rad, floor)
    ang = 0.5 * np.arctan2(2.0 * b, a - c)
    co, si = np.cos(ang), np.sin(ang)
    out = np.empty_like(cov)
    out[:, 0, 0] = lam1 * co * co + lam2 * si * si
    out[:, 1, 1] = lam1 * si * si + lam2 * co * co
    out[:, 0, 1] = out[:, 1, 0] = (lam1 - lam2) * co * si
    return out


def validate_binary_image(
    image: object, camera: PinholeCamera, name: str = "camera.image"
) -> np.ndarray:
    """Check a segmented image: (height, width), bool or uint8 with values {0, 1} or {0, 255}."""
    img = np.asarray(image)
    if img.shape != (camera.height, camera.width):
        raise FusionInputError(
            f"{name}: shape {img.shape} does not match the camera's (height, width) = "
            f"({camera.height}, {camera.width})"
        )
    if img.dtype == np.bool_:
        return img
    if img.dtype != np.uint8:
        raise FusionInputError(f"{name}: dtype {img.dtype}, expected bool or uint8 (binary)")
    vals = np.unique(img)
    if not (set(vals.tolist()) <= {0, 1} or set(vals.tolist()) <= {0, 255}):
        raise FusionInputError(f"{name}: not binary, values {vals[:6].tolist()}...")
    return img != 0


@dataclass(frozen=True, eq=False)
class CameraReading:
    """One segmented camera image with the pose it was taken from.

    Attributes:
        time_s: time stamp, seconds (grid clock).
        image: (height, width) binary segmentation (bool, or uint8 0/1 or 0/255).
        camera: intrinsics.
        pose: camera pose estimate (OpenCV axes, see :mod:`fusion.geometry`).
        pose_covariance: (6, 6) covariance of the pose estimate.
        model: segmentation performance (``IR_CAMERA``, ``VISUAL_CAMERA`` or calibrated).
        visibility: optional (ny, nx) bool per-cell mask; False cells are not updated.
        depth_m: optional (height, width) depth along the optical axis (m, inf for sky); cells
            deeper than the depth at their pixel plus ``depth_tolerance_m`` are occluded.
        depth_tolerance_m: see ``depth_m``.
        kappa: UT parameter (None = ``3 - n``).
        source: label carried into the increment.
    """

    time_s: float
    image: np.ndarray
    camera: PinholeCamera
    pose: Pose
    pose_covariance: np.ndarray
    model: CameraSensorModel = VISUAL_CAMERA
    visibility: np.ndarray | None = None
    depth_m: np.ndarray | None = None
    depth_tolerance_m: float = 2.0
    kappa: float | None = None
    source: str = "camera"

    def __post_init__(self) -> None:
        if not isinstance(self.pose, Pose):
            raise FusionInputError(f"camera.pose: expected a Pose, got {type(self.pose)}")
        object.__setattr__(self, "image", validate_binary_image(self.image, self.camera))
        object.__setattr__(
            self, "pose_covariance", pose_covariance(self.pose_covariance, "camera.pose_covariance")
        )
        if self.depth_m is not None:
            d = np.asarray(self.depth_m, dtype=np.float64)
            if d.shape != (self.camera.height, self.camera.width):
                raise FusionInputError(
                    f"camera.depth_m: shape {d.shape}, expected ({self.camera.height}, "
                    f"{self.camera.width})"
                )
            if np.any(np.isnan(d)) or np.any(d <= 0.0):
                raise FusionInputError("camera.depth_m: depths must be > 0 (inf for sky), no NaN")
            object.__setattr__(self, "depth_m", d)
        positive("camera.depth_tolerance_m", self.depth_tolerance_m, allow_zero=True)
        if self.visibility is not None:
            vis = np.asarray(self.visibility)
            if vis.dtype != np.bool_ or vis.ndim != 2:
                raise FusionInputError(
                    f"camera.visibility: expected a 2D bool mask, got {vis.dtype} {vis.shape}"
                )
            object.__setattr__(self, "visibility", vis)

    def increment(self, geometry, rng: np.random.Generator | None = None) -> LogOddsIncrement:
        """Log likelihood ratio over the cells the camera sees (deterministic: ``rng`` unused)."""
        return camera_increment(self, geometry)


def camera_candidates(
    reading: CameraReading, geometry
) -> tuple[tuple[slice, slice] | None, np.ndarray, np.ndarray]:
    """Window of the footprint, and the window cells (flat indices) the image may update.

    Returns ``(window, flat_index, xyz)``: the cells whose nominal projection is on the image,
    in front of the camera, within range and visible; ``xyz`` their (N, 3) centres.
    """
    if reading.visibility is not None and reading.visibility.shape != geometry.shape:
        raise FusionInputError(
            f"camera.visibility: shape {reading.visibility.shape} does not match the grid "
            f"{geometry.shape}"
        )
    cam, model = reading.camera, reading.model
    us = np.linspace(-0.5, cam.width - 0.5, _WINDOW_RAYS)
    vs = np.linspace(-0.5, cam.height - 0.5, _WINDOW_RAYS)
    uu, vv = np.meshgrid(us, vs)
    dirs = np.stack(
        [(uu.ravel() - cam.cx) / cam.fx, (vv.ravel() - cam.cy) / cam.fy, np.ones(uu.size)], 1
    )
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    s_pose = psd_sqrt(reading.pose_covariance) * np.sqrt(3.0)
    poses = [reading.pose] + [reading.pose.perturbed(s * d) for d in s_pose.T for s in (1.0, -1.0)]
    bounds = rays_slab_bounds(poses, dirs, model.range_m, geometry.elevation_range_m)
    window = None if bounds is None else geometry.window_from_xy_bounds(*bounds)
    empty = np.zeros(0, dtype=np.intp)
    if window is None:
        return None, empty, np.zeros((0, 3))
    rows, cols = window
    xyz = geometry.cell_xyz(rows, cols).reshape(-1, 3)
    uv, depth = project_points(cam, reading.pose, xyz)
    dist = np.linalg.norm(xyz - reading.pose.position_m, axis=1)
    keep = (depth > model.near_m) & cam.inside(uv) & (dist < model.range_m)
    if reading.visibility is not None:
        keep &= reading.visibility[rows, cols].ravel()
    if reading.depth_m is not None:
        idx = np.flatnonzero(keep)
        pix = np.rint(uv[idx]).astype(np.intp)
        pix[:, 0] = np.clip(pix[:, 0], 0, cam.width - 1)
        pix[:, 1] = np.clip(pix[:, 1], 0, cam.height - 1)
        seen = depth[idx] <= reading.depth_m[pix[:, 1], pix[:, 0]] + reading.depth_tolerance_m
        keep[idx[~seen]] = False
    flat = np.flatnonzero(keep)
    return window, flat, xyz[flat]


def camera_increment(reading: CameraReading, geometry) -> LogOddsIncrement:
    """Eqs. (14)-(15) over the camera's footprint: the UT path (fast)."""
    window, flat, xyz = camera_candidates(reading, geometry)
    if window is None or flat.size == 0:
        return LogOddsIncrement.empty(reading.time_s, reading.source)
    rows, cols = window
    h, w = rows.stop - rows.start, cols.stop - cols.start
    gx, gy = geometry.elevation_gradient
    cell_sqrt = cell_extent_sqrt(
        geometry.resolution_m,
        gx[rows, cols].ravel()[flat],
        gy[rows, cols].ravel()[flat],
        geometry.elevation_sigma_m,
    )
    mean, cov, depth_min = unscented_pixel_gaussians(
        reading.camera, reading.pose, reading.pose_covariance, xyz, cell_sqrt, reading.kappa
    )
    ok = depth_min > reading.model.near_m
    f = GaussianImageExpectation(reading.image).expect(mean[ok], cov[ok])
    dist = np.linalg.norm(xyz[ok] - reading.pose.position_m, axis=1)
    values = np.zeros(h * w, dtype=LOGODDS_DTYPE)
    values[flat[ok]] = camera_log_ratio(reading.model, f, dist)
    return LogOddsIncrement(
        reading.time_s, rows.start, cols.start, values.reshape(h, w), reading.source
    )
