"""Likelihood of a segmented camera image, paper section 3.3, eqs. (14)-(15).

A camera (IR or visual) delivers a binary image in which true pixels were segmented as fire.
Each cell centre ``x_i`` projects through the pinhole model of eq. (14),
``s m = A [R | t] x``, with intrinsics ``A = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` (pixel
centres at integer coordinates, OpenCV's convention). The pose estimate ``q_j`` comes with a
6x6 covariance and the cell has an extent (uniform over its square, following the terrain slope,
plus the DEM error); both are propagated with the Unscented Transform
(:mod:`fusion.unscented`) to a Gaussian ``N(mu_i, Sigma_i)`` on the pixel ``m_{j,i}``, and
``f_i = sum_m s(m) p(m)`` is the Gaussian-weighted fire fraction of the binary image ``s``
(:mod:`fusion.image_expectation`), the probability that the cell's pixel is segmented fire.
Two likelihoods are built on that one ``f_i`` (:attr:`CameraSensorModel.likelihood`):

``"paper"`` (the default), eq. (15) as written, sums ``p(s | m) p(m)`` under each hypothesis
and takes the ratio of the two sums::

    p(S | h_i)  = P_D f_i + (1 - P_D) (1 - f_i)       (eq. 10 on fire pixels, 12 elsewhere)
    p(S | ~h_i) = P_F f_i + (1 - P_F) (1 - f_i)       (eqs. 11 and 13)

The ratio exceeds 1 exactly when ``f_i > 1/2``, whatever ``P_D`` and ``P_F``: a cell gains
evidence only when more than half of its pixel Gaussian is fire.

``"marginal"`` is eq. (7) itself under the image model that eqs. (10)-(13)
describe. Given the pose ``q``, cell ``i`` explains one pixel, ``m_i(q)``: it is fire with
probability ``P_D`` under ``h_i`` and ``P_F`` under ``~h_i``; every other pixel is whatever
the rest of the world makes it, with the same distribution ``p_0`` under both hypotheses (that
is what ``~h_i`` means for the pixels cell ``i`` does not explain). Then, with ``s_i(q)`` the
value of the pixel ``m_i(q)``::

    p(S | ~h_i, q) = p_0(S)                                        (pose-free)
    p(S | h_i, q)  = p_0(S) rho(s_i(q)),   rho(1) = P_D / P_F,   rho(0) = (1 - P_D) / (1 - P_F)

and eq. (7) integrates the pose out of the numerator only::

    Lambda_i = p(S | h_i) / p(S | ~h_i) = E_q[rho(s_i(q))]
             = f_i P_D / P_F + (1 - f_i) (1 - P_D) / (1 - P_F)

the expectation of the per-pixel likelihood ratio, with the same ``f_i``, so at the same cost.
Since ``rho(1) - rho(0) = (P_D - P_F) / (P_F (1 - P_F))`` and ``1 - rho(0) = (P_D - P_F) /
(1 - P_F)``, ``Lambda_i > 1`` exactly when ``f_i > P_F`` (for ``P_D > P_F``): a small or
uncertain fire raises the cells its pixels may come from instead of lowering them. The two
models agree when the pose is certain and the cell covers whole pixels (``f_i`` in {0, 1}).

**Correlated frames (the tempered likelihood).** Eq. (4) takes readings at different instants
as independent. Successive frames of one camera are not: the view, the smoke in front of the
flames and the segmenter's misses persist for seconds. Measured on ``aerial_burn``
(``firebench correlation``, :mod:`scenarios.correlation`: the log ratio at the fires' cells
over each confirmer view), the autocorrelation of the 5 Hz visual frames' log ratio is
0.6-0.75 at one frame and reaches 0 after 15-20 frames: an integrated autocorrelation time
``tau_int = dt (1 + 2 sum_k rho_k)`` of 3.3 s (2.7 s for the 1 Hz IR frames), so N frames
carry the evidence of about ``N dt / tau_int`` independent ones (the effective sample size
of a correlated series). :attr:`CameraSensorModel.evidence_weight` multiplies each frame's
log ratio by ``w = dt / tau_int`` (:func:`evidence_weight`): the power (tempered) likelihood
``p(S | h)^w``, which adds up to the evidence of the effective number of frames. ``w = 1``
(the default) is eq. (4) as written, bit for bit.

At ``w = 1`` frames are independent evidence in the grid (eq. 4); the pose *errors* of
successive frames are not (a navigation bias lasts for many frames). Under ``"marginal"`` a
bias shifts every frame's evidence the same way, so repeated frames pile evidence on the cells
around the fire that the bias points to, and its spread over the pose uncertainty adds up
frame after frame where a single pose would not. Measured over 20 seeds of each bundled
scenario (README): both models confirm the same fires, but under ``"marginal"`` the
confirmed region of the 2 m shrub of ``paper_field_test`` grows to 27 cells (7 under
``"paper"``), 58 % of its mass more than 2 m from the fire, the final error is no smaller
and the NEES falls to 0.4-0.7 (an overstated covariance), while ``"paper"`` keeps it inside
the chi-square band. That is why ``"paper"`` is the default; ``"marginal"`` is the exact
eq. (7) for readers whose pose errors are independent from frame to frame, and the one that
sees fires smaller than the pose uncertainty (:func:`camera_log_ratio`, tests).

For cameras the weighting functions of eqs. (8)-(9) depend on the distance ``d`` only:
``P_D(d) = P_edge + c(d) (P_D - P_edge)`` with ``c(d) = 1 - (d / range)^(2k)`` clipped to
[0, 1], and likewise for ``P_F`` (``P_edge`` defaults to ``P_F``, see :mod:`fusion.fire_sensor`).

**P_D = 100 % (the IR camera of Table 1).** With ``P_D(d) = 1`` a single pixel segmented as
background would give ``p(S | h_i) = 0`` and rule fire out for ever, whatever later evidence
says. ``P_D(d)`` and ``P_F(d)`` are therefore clipped to ``[epsilon, 1 - epsilon]``, and
``epsilon`` is not a free number: Table 1 prints its rates in whole per cent, so "100 %" is
any measured rate of at least 99.5 % and "0 %" any up to 0.5 %. The default
``epsilon = 0.005`` takes the largest miss (or false-alarm) rate the table allows. One
confident IR miss then lowers the log-odds by ``log(0.005 / 0.9) = -5.2`` under either
likelihood. A measured calibration replaces it by its own sample size
(:mod:`scenarios.sensor_models`: rates ``(k + 1) / (n + 2)``, Laplace's rule of succession, and
``epsilon = 1 / (n + 2)``). How much the result depends on ``epsilon`` is tested
(``tests/fusion/test_camera.py``).

Cells are left unchanged (log ratio exactly 0) when their nominal projection falls outside the
image, when they are closer than ``near_m`` or behind the camera for any sigma point, beyond the
range, or marked not visible by the caller (a per-cell visibility mask, or a depth image: a
cell deeper than the depth at its pixel plus a tolerance is occluded).

Implementation notes (:func:`camera_increment`, the hot path). The footprint's camera-frame
coordinates are separable over the grid window's rows and columns, and the range test is skipped
when the whole window is within range. The UT is evaluated per cell as deviations of the sigma
points from the nominal projection, in float32 (:class:`_SigmaPoints`: relative error ~2e-5 of
the covariance, ~1e-4 px of the mean, 1e-3 px far off the image). While it runs, the image's
scale-space levels that the cells will need (predicted from a sample of them) are built in a
background thread; which levels are built, and when, never changes a value. Every per-cell
result is independent of the other cells, bit for bit.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from fusion._detection import TABLE_1_EPSILON, tapered_probabilities, validate_detector
from fusion._validation import finite_array, positive
from fusion.errors import FusionInputError
from fusion.geometry import Pose, pose_covariance, range_disc_bounds, so3_exp, union_bounds
from fusion.image_expectation import GaussianImageExpectation, background
from fusion.logodds import LOGODDS_DTYPE, LogOddsIncrement
from fusion.unscented import psd_sqrt

#: The camera likelihoods (module docstring): eq. (7)'s marginal, and eq. (15) as written.
CAMERA_LIKELIHOODS = ("marginal", "paper")
_UT_DIM = 9  # 6 pose + 3 cell-position components
_WINDOW_RAYS = 9  # rays per image axis used to bound the footprint
_UT_CHUNK = 8192  # cells per batch of the UT
_PREFETCH_SAMPLE = 256  # cells whose covariances predict the scale-space levels needed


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
        epsilon: clip of ``P_D(d)``, ``P_F(d)`` to ``[epsilon, 1 - epsilon]``; the default is
            the resolution of Table 1 (module docstring).
        near_m: cells closer than this to the camera (along the axis) are not updated.
        likelihood: ``"marginal"`` (eq. 7: the expected per-pixel likelihood ratio) or
            ``"paper"`` (eq. 15 as written: the ratio of expected likelihoods); see the module
            docstring.
        evidence_weight: ``w`` in (0, 1], the power each frame's likelihood is raised to (its
            log ratio times ``w``; :func:`evidence_weight`); 1 is eq. (4)'s independence.
    """

    p_d: float = 0.90
    p_f: float = 0.03
    range_m: float = 500.0
    p_edge: float | None = None
    taper_exponent: float = 2.0
    epsilon: float = TABLE_1_EPSILON
    near_m: float = 0.5
    likelihood: str = "paper"
    evidence_weight: float = 1.0

    def __post_init__(self) -> None:
        validate_detector(
            "camera_model", self.p_d, self.p_f, self.p_edge, self.taper_exponent, self.epsilon
        )
        if positive("camera_model.evidence_weight", self.evidence_weight) > 1.0:
            raise FusionInputError(
                f"camera_model.evidence_weight: must be <= 1, got {self.evidence_weight!r}"
            )
        positive("camera_model.range_m", self.range_m)
        positive("camera_model.near_m", self.near_m)
        if self.likelihood not in CAMERA_LIKELIHOODS:
            raise FusionInputError(
                f"camera_model.likelihood: {self.likelihood!r} is not one of "
                f"{', '.join(CAMERA_LIKELIHOODS)}"
            )

    def detection_probabilities(self, distance_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``P_D(d)`` and ``P_F(d)`` (eqs. 8-9 with distance-only weights), clipped."""
        pe = self.p_f if self.p_edge is None else self.p_edge
        d2 = np.square(np.asarray(distance_m, dtype=np.float32) * np.float32(1.0 / self.range_m))
        c = np.clip(1.0 - d2**self.taper_exponent, 0.0, 1.0)
        return tapered_probabilities(self.p_d, self.p_f, pe, c, self.epsilon)


#: Table 1 of the paper: IR segmentation.
IR_CAMERA = CameraSensorModel(p_d=1.0, p_f=0.10)
#: Table 1 of the paper: visual segmentation.
VISUAL_CAMERA = CameraSensorModel(p_d=0.90, p_f=0.03)


def camera_log_ratio(
    model: CameraSensorModel, fire_fraction: np.ndarray, distance_m: np.ndarray
) -> np.ndarray:
    """Log likelihood ratio of cells (N,) from their Gaussian-weighted fire fraction ``f``.

    ``model.likelihood`` chooses eq. (7)'s marginal or eq. (15) as written (module
    docstring); both read the same ``f``, and both are tempered by ``model.evidence_weight``.
    Computed in float32, the precision in which increments are stored.
    """
    p_d, p_f = model.detection_probabilities(distance_m)
    f = np.asarray(fire_fraction, dtype=np.float32)
    if model.likelihood == "marginal":
        # eq. (7): E[rho] = rho0 + f (rho1 - rho0), rho1 = P_D / P_F, rho0 = (1-P_D) / (1-P_F)
        rho0 = (1.0 - p_d) / (1.0 - p_f)
        ratio = (p_d / p_f - rho0) * f
        ratio += rho0
        out = np.log(ratio, out=ratio)
    else:
        # eq. (15): p f + (1 - p) (1 - f) = (1 - p) + (2 p - 1) f, under h and under ~h
        like_h = (2.0 * p_d - 1.0) * f
        like_h += 1.0 - p_d
        like_nh = (2.0 * p_f - 1.0) * f
        like_nh += 1.0 - p_f
        like_h /= like_nh
        out = np.log(like_h, out=like_h)
    if model.evidence_weight != 1.0:  # the tempered likelihood p(S | h)^w (module docstring)
        out *= np.float32(model.evidence_weight)
    return out


def evidence_weight(frame_interval_s: float, correlation_time_s: float) -> float:
    """``w = dt / tau_int``, at most 1: the tempered likelihood's power (module docstring).

    A camera whose frames come ``frame_interval_s`` apart and whose per-frame evidence has an
    integrated autocorrelation time ``correlation_time_s`` (0: independent frames) carries
    the evidence of ``dt / tau_int`` independent frames per frame.
    """
    dt = positive("frame_interval_s", frame_interval_s)
    tau = positive("correlation_time_s", correlation_time_s, allow_zero=True)
    return 1.0 if tau <= dt else dt / tau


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
    m = xyz_m.shape[0]
    pc = pose.world_to_sensor(xyz_m)
    # columns R^T L[:, c] of the cell offsets in the camera frame, (N, column, axis)
    cols = (cell_sqrt.transpose(0, 2, 1).reshape(m * 3, 3) @ pose.rotation).reshape(m, 3, 3)
    live = [c for c in range(3) if np.any(cols[:, c])]  # columns that move the point
    offsets = np.ascontiguousarray(cols[:, live].transpose(2, 1, 0), dtype=np.float32)
    sigma = _SigmaPoints(camera, pose, pose_cov, offsets, kappa)
    mu_u, mu_v, a, b, c, depth_min = sigma.moments(pc[:, 0], pc[:, 1], pc[:, 2], offsets)
    cov = np.empty((m, 2, 2))
    cov[:, 0, 0], cov[:, 1, 1] = a, c
    cov[:, 0, 1] = cov[:, 1, 0] = b
    return np.stack([mu_u, mu_v], axis=-1).astype(np.float64), cov, depth_min


def _perturbed_poses(pose: Pose, pose_cov: np.ndarray, scale: float) -> tuple[np.ndarray, ...]:
    """The poses ``pose (+-) scale * sqrt(cov)[:, j]``: (12, 6) displacements and rotations."""
    s_pose = psd_sqrt(pose_cov) * scale
    deltas = np.concatenate([s_pose.T, -s_pose.T])
    return deltas, so3_exp(deltas[:, 3:]) @ pose.rotation


class _SigmaPoints:
    """The UT of :func:`unscented_pixel_gaussians` for one pose, from camera-frame cells.

    Divided by the nominal depth ``z0``, the camera-frame point of every sigma point is affine
    in the features ``(a0, b0, 1, 1 / z0)`` (``(a0, b0) = (x0, y0) / z0``, the nominal
    projection): for the pose points, ``R_s^T (R p + t - t_s) / z0``; for the cell offsets,
    ``(p +- q) / z0``. One matrix product gives them all, ``(X, Y, D)``, and the point projects
    to ``(X, Y) / D``. The sigma points are then handled as deviations ``d_s`` from the nominal
    projection: the weighted mean is ``nominal + w_i sum_s d_s`` and the covariance
    ``w_i sum_s d_s d_s^T - m m^T`` (``m`` the mean's offset, ``w_i`` the weight of the
    non-central points), the same UT estimate algebraically, without the cancellation of a
    negative central weight. The arithmetic runs in float32 (relative error ~2e-5 of the
    covariance, ~1e-4 px of the mean). Offset columns that are zero give sigma points on the
    nominal one, which add nothing, and are left out.

    Args:
        camera: intrinsics.
        pose: camera pose estimate.
        pose_cov: (6, 6) pose covariance.
        offsets: (3 axes, L, N) or, when all cells share them, (3, L, 1) float32: the L
            nonzero columns ``R^T L[:, c]`` of the cells' offset square roots, camera frame, m.
        kappa: UT parameter, None for ``3 - 9``.
        perturbed: :func:`_perturbed_poses` at the UT's scale, if already computed.
    """

    def __init__(
        self,
        camera: PinholeCamera,
        pose: Pose,
        pose_cov: np.ndarray,
        offsets: np.ndarray,
        kappa: float | None,
        perturbed: tuple[np.ndarray, ...] | None = None,
    ) -> None:
        """Set up the map from the cell features to the sigma points."""
        n = _UT_DIM
        k = 3.0 - n if kappa is None else float(kappa)
        scale = np.sqrt(n + k)
        self.camera = camera
        self.wi = 0.5 / (n + k)
        # pose sigma points: R_s = Exp(dtheta) R, t_s = t + dt
        if perturbed is None:
            perturbed = _perturbed_poses(pose, pose_cov, scale)
        deltas, rots = perturbed
        rot = pose.rotation
        rots_t = rots.transpose(0, 2, 1)  # R_s^T
        self.scale = np.float32(scale)
        self.per_cell = offsets.shape[2] > 1
        n_off = offsets.shape[1]
        self.n_pts = 12 + 2 * n_off
        # Rows of (X, Y, D) per sigma point: "general" ones from all four features; those of
        # points that leave the rotation unchanged (pose translations, shared cell offsets)
        # are (a0, b0, 1) + k / z0; then, per cell, the cells' own offsets.
        moved = ~np.all(deltas[:, 3:] == 0.0, axis=1)  # the rotation changes
        lin = (rots_t[moved] @ rot).transpose(1, 0, 2)  # (3, G, 3): R_s^T R
        shift = -np.einsum("sij,sj->is", rots_t, deltas[:, :3])  # (3, 12): -R_s^T dt
        self.n_general = int(moved.sum())
        k_iz = [shift[:, ~moved]]
        if not self.per_cell:  # the same offsets for every cell: sigma points +-q
            q = offsets[:, :, 0] * scale
            k_iz.append(np.stack([q, -q], axis=2).reshape(3, -1))
        self.k_iz = np.concatenate(k_iz, axis=1).astype(np.float32)[:, :, None]
        with_iz = bool(np.any(shift[:, moved]))
        gmat = np.concatenate([lin, shift[:, moved, None]], axis=2) if with_iz else lin
        self.gmat = gmat.astype(np.float32)  # (3, G, K) with K = 4 or 3 features

    def _fill(self, buf: np.ndarray, fs: np.ndarray, q: np.ndarray | None) -> None:
        """The sigma points' ``(X, Y, D)``, (3, points, C), of cells with features ``fs``."""
        g, k = self.n_general, self.gmat.shape[2]
        t = g + self.k_iz.shape[1]
        if g:  # without BLAS: OpenBLAS would run these thin products on its threads, which
            # then spin for the CPU that the background scale-space construction is using
            np.einsum("aij,jk->aik", self.gmat, fs[:k], out=buf[:, :g])
        np.multiply(self.k_iz, fs[3], out=buf[:, g:t])
        buf[:, g:t] += fs[:3, None, :]
        if q is not None:
            qs = q * fs[3]
            np.add(fs[:3, None, :], qs, out=buf[:, t::2])
            np.subtract(fs[:3, None, :], qs, out=buf[:, t + 1 :: 2])

    def moments(
        self, x0: np.ndarray, y0: np.ndarray, z0: np.ndarray, offsets: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """The pixel Gaussians of cells at camera-frame ``(x0, y0, z0)`` (m, (N,) each).

        ``offsets`` are theirs (as in the constructor; the same array when shared).

        Returns:
            ``(mu_u, mu_v, a, b, c, depth_min)``: (N,) float32 pixel means and covariance
            entries ``[[a, b], [b, c]]`` (px^2), and the smallest sigma-point depth (m).
        """
        if x0.shape[0] == 1:  # as one of two cells: a single column would be summed pairwise
            two = self.moments(*(np.repeat(v, 2, axis=-1) for v in (x0, y0, z0, offsets)))
            return tuple(v[:1] for v in two)
        feats, sums, depth_min = self._sums(x0, y0, z0, offsets)
        behind = depth_min <= 0.0
        if behind.any():  # a sigma point behind the camera: keep finite, the cell is dropped
            sums[:5, behind] = 0.0
        camera = self.camera
        fx, fy, wi = np.float32(camera.fx), np.float32(camera.fy), np.float32(self.wi)
        su, sv = sums[0] * wi, sums[1] * wi
        mu_u = (feats[0] + su) * fx + np.float32(camera.cx)
        mu_v = (feats[1] + sv) * fy + np.float32(camera.cy)
        a, b, c = self._covariances(sums)
        return mu_u, mu_v, a, b, c, depth_min

    def covariances(
        self, x0: np.ndarray, y0: np.ndarray, z0: np.ndarray, offsets: np.ndarray, near: float
    ) -> tuple[np.ndarray, ...]:
        """Only the covariance entries ``(a, b, c)`` of :meth:`moments`.

        They are NaN for the cells that :func:`camera_increment` leaves out, those with a sigma
        point closer than ``near``.
        """
        if x0.shape[0] == 1:
            cells = (np.repeat(v, 2, axis=-1) for v in (x0, y0, z0, offsets))
            return tuple(v[:1] for v in self.covariances(*cells, near))
        _, sums, depth_min = self._sums(x0, y0, z0, offsets)
        sums[:5, depth_min <= near] = np.nan
        return self._covariances(sums)

    def _covariances(self, sums: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(a, b, c)`` from the sums of the deviations and of their products."""
        camera = self.camera
        fx, fy, wi = np.float32(camera.fx), np.float32(camera.fy), np.float32(self.wi)
        su, sv = sums[0] * wi, sums[1] * wi
        a = (sums[2] * wi - su * su) * (fx * fx)
        b = (sums[4] * wi - su * sv) * (fx * fy)
        c = (sums[3] * wi - sv * sv) * (fy * fy)
        # A negative centre weight (kappa < 0) can make the estimate slightly indefinite.
        floor = np.float32(1e-9)
        low = np.flatnonzero((a < floor) | ((a - floor) * (c - floor) < b * b))
        if low.size:
            fixed = _floor_eigen(a[low].astype(np.float64), b[low], c[low], 1e-9)
            a[low], b[low], c[low] = fixed
        return a, b, c

    def _sums(
        self, x0: np.ndarray, y0: np.ndarray, z0: np.ndarray, offsets: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Features (4, N), sums (6, N) of the deviations, and the smallest depth (N,).

        The sums are, per cell: ``sum du``, ``sum dv``, ``sum du^2``, ``sum dv^2``,
        ``sum du dv`` over the non-central sigma points, and the smallest ``D``.
        """
        m = x0.shape[0]
        n_pts = self.n_pts
        with np.errstate(divide="ignore"):
            iz = 1.0 / z0
        feats = np.empty((4, m), dtype=np.float32)
        np.multiply(x0, iz, out=feats[0], casting="same_kind")
        np.multiply(y0, iz, out=feats[1], casting="same_kind")
        feats[2] = 1.0
        feats[3] = iz
        if not np.all(np.isfinite(feats[3])):  # on the camera plane: finite, dropped later
            feats[:, ~np.isfinite(feats[3])] = 0.0
        q = offsets * self.scale if self.per_cell else None
        sums = np.empty((6, m), dtype=np.float32)
        # the smallest depth z0 D is z0 times the largest D behind the camera (z0 < 0)
        largest = np.empty(m, dtype=np.float32) if z0.min() <= 0.0 else None
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            for st in range(0, m, _UT_CHUNK):
                # never a single column: numpy would sum it pairwise rather than row by row
                sl = slice(max(min(st, m - 2), 0), min(st + _UT_CHUNK, m))
                fs = feats[:, sl]
                buf = np.empty((3, n_pts, sl.stop - sl.start), dtype=np.float32)
                self._fill(buf, fs, None if q is None else q[:, :, sl])
                du, dv, den = buf
                den.min(axis=0, out=sums[5, sl])
                if largest is not None:
                    den.max(axis=0, out=largest[sl])
                inv = np.reciprocal(den, out=den)
                du *= inv
                du -= fs[0]
                dv *= inv
                dv -= fs[1]
                du.sum(axis=0, out=sums[0, sl])
                dv.sum(axis=0, out=sums[1, sl])
                np.einsum("ij,ij->j", du, du, out=sums[2, sl])
                np.einsum("ij,ij->j", dv, dv, out=sums[3, sl])
                np.einsum("ij,ij->j", du, dv, out=sums[4, sl])
        depth_min = z0 * np.minimum(sums[5], 1.0)
        if largest is not None:
            depth_min = np.where(z0 > 0.0, depth_min, z0 * np.maximum(largest, 1.0))
        return feats, sums, depth_min


def _floor_eigen(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, floor: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Covariances ``[[a, b], [b, c]]`` with their eigenvalues raised to at least ``floor``."""
    tr, rad = 0.5 * (a + c), np.sqrt(0.25 * (a - c) ** 2 + b * b)
    lam1, lam2 = np.maximum(tr + rad, floor), np.maximum(tr - rad, floor)
    ang = 0.5 * np.arctan2(2.0 * b, a - c)
    co, si = np.cos(ang), np.sin(ang)
    return (
        lam1 * co * co + lam2 * si * si,
        (lam1 - lam2) * co * si,
        lam1 * si * si + lam2 * co * co,
    )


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
    fp = _footprint(reading, geometry)
    if fp is None:
        return None, np.zeros(0, dtype=np.intp), np.zeros((0, 3))
    window, flat = fp.window, fp.flat
    w = window[1].stop - window[1].start
    xyz = np.empty((flat.size, 3))
    xyz[:, 0] = fp.x_m.take(flat % w)
    xyz[:, 1] = fp.y_m.take(flat // w)
    xyz[:, 2] = fp.z_m.take(flat)
    return window, flat, xyz


@dataclass(frozen=True, eq=False)
class _Footprint:
    """Cells a reading may update (:func:`_footprint`)."""

    window: tuple[slice, slice]
    flat: np.ndarray  # flat indices into the window of the kept cells
    x_m: np.ndarray  # (w,) world x of the window's columns
    y_m: np.ndarray  # (h,) world y of its rows
    z_m: np.ndarray  # (h * w,) cell elevations
    cam_xyz: tuple[np.ndarray, np.ndarray, np.ndarray]  # camera-frame coordinates of kept cells
    dist2_m2: np.ndarray  # squared distances to the camera of the kept cells


@functools.lru_cache(maxsize=8)
def _border_rays(fx: float, fy: float, cx: float, cy: float, width: int, height: int) -> np.ndarray:
    """Unit camera-frame rays through a grid of points spanning the image, (M, 3)."""
    us = np.linspace(-0.5, width - 0.5, _WINDOW_RAYS)
    vs = np.linspace(-0.5, height - 0.5, _WINDOW_RAYS)
    uu, vv = np.meshgrid(us, vs)
    dirs = np.stack([(uu.ravel() - cx) / fx, (vv.ravel() - cy) / fy, np.ones(uu.size)], 1)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    dirs.setflags(write=False)
    return dirs


def _footprint_bounds(
    reading: CameraReading, geometry, perturbed: tuple[np.ndarray, ...]
) -> tuple[float, ...] | None:
    """XY bounds of the view (rays at the image border, poses at +-sqrt(3) sigma).

    The same bound as :func:`fusion.geometry.rays_slab_bounds` over the nominal and the 12
    perturbed poses (:func:`_perturbed_poses` at the scale sqrt(3)), all at once, including
    the range disc when a ray is cut by the range or misses the slab.
    """
    cam = reading.camera
    dirs = _border_rays(cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height)
    rots = np.concatenate([reading.pose.rotation[None], perturbed[1]])  # (13, 3, 3)
    pos = reading.pose.position_m + np.concatenate([np.zeros((1, 3)), perturbed[0][:, :3]])
    d = dirs @ rots.transpose(0, 2, 1)  # world ray directions (13, M, 3)
    z_lo, z_hi = geometry.elevation_range_m
    z0 = pos[:, 2:3]
    dz = d[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        s_a = (z_lo - z0) / dz
        s_b = (z_hi - z0) / dz
    s0 = np.minimum(s_a, s_b)
    s1 = np.maximum(s_a, s_b)
    level = dz == 0.0
    if level.any():  # rays parallel to the slab: all of it or nothing
        inside = np.broadcast_to((z_lo <= z0) & (z0 <= z_hi), dz.shape)
        s0[level] = np.where(inside[level], -np.inf, np.inf)
        s1[level] = np.where(inside[level], np.inf, -np.inf)
    rng_m = reading.model.range_m
    clipped = bool(np.any((s1 > rng_m) | (s1 < 0.0)))  # see fusion.geometry.rays_slab_bounds
    np.maximum(s0, 0.0, out=s0)
    np.minimum(s1, rng_m, out=s1)
    ok = s0 <= s1
    if not ok.any():
        return None
    lo, hi = [np.inf, np.inf], [-np.inf, -np.inf]
    for s in (s0, s1):
        for ax in range(2):
            e = pos[:, ax : ax + 1] + s * d[..., ax]
            lo[ax] = min(lo[ax], float(e.min(where=ok, initial=np.inf)))
            hi[ax] = max(hi[ax], float(e.max(where=ok, initial=-np.inf)))
    box = (lo[0], hi[0], lo[1], hi[1])
    if clipped:  # the far edge is the range sphere between the rays: add the range disc
        box = union_bounds(box, range_disc_bounds(pos, rng_m, (z_lo, z_hi)))
    return box


def _footprint(
    reading: CameraReading, geometry, perturbed: tuple[np.ndarray, ...] | None = None
) -> _Footprint | None:
    """:func:`camera_candidates` with the intermediate results the UT path reuses.

    ``perturbed``: :func:`_perturbed_poses` at the scale sqrt(3), if already known.
    """
    if reading.visibility is not None and reading.visibility.shape != geometry.shape:
        raise FusionInputError(
            f"camera.visibility: shape {reading.visibility.shape} does not match the grid "
            f"{geometry.shape}"
        )
    cam, model, pose = reading.camera, reading.model, reading.pose
    if perturbed is None:
        perturbed = _perturbed_poses(pose, reading.pose_covariance, np.sqrt(3.0))
    bounds = _footprint_bounds(reading, geometry, perturbed)
    window = None if bounds is None else geometry.window_from_xy_bounds(*bounds)
    if window is None:
        return None
    rows, cols = window
    ny, nx = geometry.shape
    res = geometry.resolution_m
    x_m = geometry.origin_m[0] + (np.arange(nx)[cols] + 0.5) * res  # as GridGeometry.cell_xy
    y_m = geometry.origin_m[1] + (np.arange(ny)[rows] + 0.5) * res
    z_m = geometry.elevation_m[rows, cols]
    z_lo, z_hi = geometry.elevation_range_m
    # camera-frame coordinates (x - t) R, separable over the window's rows and columns
    rot, t = pose.rotation, pose.position_m
    dx, dy = x_m - t[0], y_m - t[1]
    if z_lo == z_hi:  # flat terrain: the elevation term is a constant
        pc = [
            (dx * rot[0, a])[None, :] + (dy * rot[1, a] + (z_lo - t[2]) * rot[2, a])[:, None]
            for a in range(3)
        ]
    else:
        dz = z_m - t[2]
        pc = [
            (dx * rot[0, a])[None, :] + (dy * rot[1, a])[:, None] + dz * rot[2, a] for a in range(3)
        ]
    depth = pc[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = cam.fx * pc[0] / depth + cam.cx
        v = cam.fy * pc[1] / depth + cam.cy
    keep = depth > model.near_m
    keep &= u >= -0.5
    keep &= u < cam.width - 0.5
    keep &= v >= -0.5
    keep &= v < cam.height - 0.5
    # the range test, unless the whole window (and its elevations) is within range
    far = max(abs(dx[0]), abs(dx[-1])) ** 2 + max(abs(dy[0]), abs(dy[-1])) ** 2
    far += max(abs(z_lo - t[2]), abs(z_hi - t[2])) ** 2
    if far >= 0.999 * model.range_m**2:
        keep &= pc[0] * pc[0] + pc[1] * pc[1] + depth * depth < model.range_m**2
    if reading.visibility is not None:
        keep &= reading.visibility[rows, cols]
    keep = keep.ravel()
    if reading.depth_m is not None:
        idx = np.flatnonzero(keep)
        pu = np.clip(np.rint(u.ravel()[idx]).astype(np.intp), 0, cam.width - 1)
        pv = np.clip(np.rint(v.ravel()[idx]).astype(np.intp), 0, cam.height - 1)
        seen = depth.ravel()[idx] <= reading.depth_m[pv, pu] + reading.depth_tolerance_m
        keep[idx[~seen]] = False
    flat = np.flatnonzero(keep)
    px, py, pz = (p.ravel().take(flat) for p in pc)
    dist2 = px * px + py * py + pz * pz
    return _Footprint(window, flat, x_m, y_m, z_m.ravel(), (px, py, pz), dist2)


def _cell_offsets(
    pose: Pose, geometry, window: tuple[slice, slice], flat: np.ndarray
) -> np.ndarray:
    """Columns ``R^T L[:, c]`` of :func:`cell_extent_sqrt` in the camera frame.

    Returns (3 axes, L, N) float32, or (3, L, 1) where every cell has the same (flat terrain);
    the DEM error's column is left out when ``elevation_sigma_m`` is 0.
    """
    rot = pose.rotation
    s = geometry.resolution_m / np.sqrt(12.0)
    sigma_z = geometry.elevation_sigma_m
    z_lo, z_hi = geometry.elevation_range_m
    sloped = False
    if z_lo != z_hi:
        gx, gy = geometry.elevation_gradient
        gx, gy = gx[window], gy[window]
        sloped = bool(np.any(gx) or np.any(gy))
    n_off = 3 if sigma_z > 0.0 else 2
    offsets = np.empty((3, n_off, flat.size if sloped else 1), dtype=np.float32)
    for a in range(3):
        offsets[a, 0] = s * rot[0, a]
        offsets[a, 1] = s * rot[1, a]
        if n_off == 3:
            offsets[a, 2] = sigma_z * rot[2, a]
    if sloped:  # the cell square on the terrain plane: L[2, :2] = s * gradient
        gxs, gys = gx.ravel().take(flat), gy.ravel().take(flat)
        for a in range(3):
            offsets[a, 0] += (s * rot[2, a]) * gxs
            offsets[a, 1] += (s * rot[2, a]) * gys
    return offsets


def camera_increment(reading: CameraReading, geometry) -> LogOddsIncrement:
    """Eqs. (14)-(15) over the camera's footprint: the UT path (fast)."""
    perturbed = _perturbed_poses(reading.pose, reading.pose_covariance, np.sqrt(3.0))
    fp = _footprint(reading, geometry, perturbed)
    if fp is None or fp.flat.size == 0:
        return LogOddsIncrement.empty(reading.time_s, reading.source)
    rows, cols = fp.window
    h, w = rows.stop - rows.start, cols.stop - cols.start
    flat, (x0, y0, z0) = fp.flat, fp.cam_xyz
    offsets = _cell_offsets(reading.pose, geometry, fp.window, flat)
    n_k = _UT_DIM + (3.0 - _UT_DIM if reading.kappa is None else float(reading.kappa))
    sigma = _SigmaPoints(
        reading.camera,
        reading.pose,
        reading.pose_covariance,
        offsets,
        reading.kappa,
        perturbed if n_k == 3.0 else None,  # the footprint's poses are the UT's sigma points
    )
    expectation = GaussianImageExpectation(reading.image)
    pool = background()
    pending = None
    if expectation.any_fire and pool is not None:
        # Build the image's scale-space levels (OpenCV, off the GIL) in the background while
        # the UT runs here: the levels needed are predicted from a sample of the cells.
        sample = slice(None, None, max(flat.size // _PREFETCH_SAMPLE, 1))
        sample_off = offsets[:, :, sample] if offsets.shape[2] > 1 else offsets
        sa, sb, sc = sigma.covariances(
            x0[sample], y0[sample], z0[sample], sample_off, reading.model.near_m
        )
        pending = pool.submit(expectation.prefetch, sa, sb, sc)
    try:
        mu_u, mu_v, a, b, c, depth_min = sigma.moments(x0, y0, z0, offsets)
    finally:
        if pending is not None:
            pending.result()
    ok = depth_min > reading.model.near_m
    dist = np.sqrt(fp.dist2_m2)
    if not ok.all():
        idx = np.flatnonzero(ok)
        flat, dist = flat[idx], dist[idx]
        mu_u, mu_v, a, b, c = (x[idx] for x in (mu_u, mu_v, a, b, c))
    f = expectation.expect_moments(mu_u, mu_v, a, b, c)
    values = np.zeros(h * w, dtype=LOGODDS_DTYPE)
    values[flat] = camera_log_ratio(reading.model, f, dist)
    return LogOddsIncrement(
        reading.time_s, rows.start, cols.start, values.reshape(h, w), reading.source
    )
