"""Cameras and sensor mounts: MuJoCo cameras that draw with exactly the fuser's pinhole model.

Intrinsics follow OpenCV, as ``fusion.PinholeCamera`` does: ``K = [[fx, 0, cx], [0, fy, cy],
[0, 0, 1]]`` in pixels with pixel centres at integer coordinates, image ``+x`` right and ``+y``
down, the optical axis ``+z``. MuJoCo cameras look along their local ``-z`` with ``+y`` up, so a
sensor rotation ``R_cv`` (columns: the sensor axes in the parent frame) becomes the MuJoCo
camera frame ``R_cv diag(1, -1, -1)``.

MuJoCo (``sensorsize`` / ``focal_pixel`` / ``principal_pixel``) draws the principal point at
``(W/2 - px, H/2 - py)`` in pixel-edge coordinates (pixel ``i`` spans ``[i, i + 1)``), found by
rendering markers and kept honest by ``tests/scenes/test_cameras.py``. An OpenCV principal point
``(cx, cy)`` at pixel-centre coordinates is ``(cx + 0.5, cy + 0.5)`` in edge coordinates, hence
``principal_pixel = (W/2 - cx - 0.5, H/2 - cy - 0.5)``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from scenes._validation import positive

_CV_TO_MJ = np.diag([1.0, -1.0, -1.0])  # OpenCV camera axes -> MuJoCo camera axes


class CameraError(ValueError):
    """Invalid camera intrinsics or mount; the message names the field."""


def _positive(name: str, value: float) -> float:
    return positive(name, value, CameraError)


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels (OpenCV convention, pixel centres at integers).

    Attributes:
        fx_px, fy_px: focal lengths, pixels.
        cx_px, cy_px: principal point, pixels.
        width_px, height_px: image size, pixels.
    """

    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    width_px: int
    height_px: int

    def __post_init__(self) -> None:
        for name in ("fx_px", "fy_px"):
            object.__setattr__(self, name, _positive(f"camera.{name}", getattr(self, name)))
        for name in ("width_px", "height_px"):
            v = getattr(self, name)
            if not (isinstance(v, int | np.integer) and v > 0):
                raise CameraError(f"camera.{name}: must be a positive integer, got {v!r}")
            object.__setattr__(self, name, int(v))
        for name, size in (("cx_px", self.width_px), ("cy_px", self.height_px)):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and -0.5 <= v <= size - 0.5):
                raise CameraError(f"camera.{name}: must lie on the image, got {v!r}")
            object.__setattr__(self, name, v)

    @classmethod
    def from_hfov(cls, hfov_deg: float, width_px: int, height_px: int) -> CameraIntrinsics:
        """Square pixels, centred principal point, horizontal field of view in degrees."""
        hfov = _positive("camera.hfov_deg", hfov_deg)
        if hfov >= 180.0:
            raise CameraError(f"camera.hfov_deg: must be < 180, got {hfov_deg!r}")
        f = 0.5 * width_px / math.tan(math.radians(0.5 * hfov))
        return cls(f, f, 0.5 * (width_px - 1), 0.5 * (height_px - 1), width_px, height_px)

    @classmethod
    def from_sensor(
        cls,
        focal_length_mm: float,
        sensor_width_mm: float,
        sensor_height_mm: float,
        width_px: int,
        height_px: int,
    ) -> CameraIntrinsics:
        """From a lens focal length and the sensor's active area (centred principal point)."""
        f_mm = _positive("camera.focal_length_mm", focal_length_mm)
        fx = f_mm * width_px / _positive("camera.sensor_width_mm", sensor_width_mm)
        fy = f_mm * height_px / _positive("camera.sensor_height_mm", sensor_height_mm)
        return cls(fx, fy, 0.5 * (width_px - 1), 0.5 * (height_px - 1), width_px, height_px)

    @property
    def matrix(self) -> np.ndarray:
        """(3, 3) float64 ``K``."""
        return np.array(
            [[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]]
        )

    @property
    def hfov_deg(self) -> float:
        """Horizontal field of view through the image edges, degrees (centred principal point)."""
        return math.degrees(2.0 * math.atan(0.5 * self.width_px / self.fx_px))

    @property
    def vfov_deg(self) -> float:
        """Vertical field of view through the image edges, degrees (centred principal point)."""
        return math.degrees(2.0 * math.atan(0.5 * self.height_px / self.fy_px))


def rotation_to_quat(rotation: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix -> (4,) unit quaternion ``(w, x, y, z)`` (MuJoCo's order)."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=np.float64).ravel())
    return quat


def add_camera(
    body: mujoco.MjsBody,
    name: str,
    intrinsics: CameraIntrinsics,
    *,
    pos_m: np.ndarray,
    rotation_cv: np.ndarray,
) -> mujoco.MjsCamera:
    """Add a MuJoCo camera that renders with exactly ``intrinsics``.

    Args:
        body: the parent body (a vehicle, its gimbal, or the world body).
        name: camera name (the spec adds any attach prefix).
        intrinsics: pixels; the renderer must render at ``width_px`` x ``height_px``.
        pos_m: (3,) position in the parent body frame, metres.
        rotation_cv: (3, 3) OpenCV sensor axes in the parent body frame (columns x right,
            y down, z optical axis).
    """
    rot = np.asarray(rotation_cv, dtype=np.float64)
    if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6):
        raise CameraError(f"camera {name!r}.rotation_cv: need a (3, 3) rotation matrix")
    k = intrinsics
    cam = body.add_camera(name=name, pos=np.asarray(pos_m, dtype=np.float64).tolist())
    cam.quat = rotation_to_quat(rot @ _CV_TO_MJ).tolist()
    cam.resolution = [k.width_px, k.height_px]
    cam.sensor_size = [float(k.width_px), float(k.height_px)]  # 1 length unit = 1 pixel
    cam.focal_pixel = [k.fx_px, k.fy_px]
    cam.principal_pixel = [
        0.5 * k.width_px - k.cx_px - 0.5,
        0.5 * k.height_px - k.cy_px - 0.5,
    ]
    return cam


def camera_pose_cv(data: mujoco.MjData, camera_id: int) -> tuple[np.ndarray, np.ndarray]:
    """True world pose of a camera in the OpenCV convention.

    Returns:
        ``(rotation, position_m)``: (3, 3) sensor-to-world rotation (columns: image x, image y,
        optical axis in world ENU) and (3,) world position, metres.
    """
    rot_mj = data.cam_xmat[camera_id].reshape(3, 3)
    return rot_mj @ _CV_TO_MJ, data.cam_xpos[camera_id].copy()


@dataclass(frozen=True)
class SensorMount:
    """A non-imaging sensor's mount (the UV fire detector): a site with a boresight.

    Attributes:
        aperture_x_deg: full aperture about the sensor's x axis direction (horizontal), degrees.
        aperture_y_deg: full aperture in the sensor's y direction, degrees.
        range_m: maximum range, metres.
    """

    aperture_x_deg: float
    aperture_y_deg: float
    range_m: float

    def __post_init__(self) -> None:
        for name in ("aperture_x_deg", "aperture_y_deg"):
            v = _positive(f"mount.{name}", getattr(self, name))
            if v >= 180.0:
                raise CameraError(f"mount.{name}: must be < 180, got {v!r}")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "range_m", _positive("mount.range_m", self.range_m))


def add_sensor_site(
    body: mujoco.MjsBody, name: str, *, pos_m: np.ndarray, rotation_cv: np.ndarray
) -> mujoco.MjsSite:
    """A site whose frame is the sensor frame (OpenCV: ``+z`` is the boresight)."""
    rot = np.asarray(rotation_cv, dtype=np.float64)
    if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6):
        raise CameraError(f"sensor site {name!r}.rotation_cv: need a (3, 3) rotation matrix")
    site = body.add_site(name=name, pos=np.asarray(pos_m, dtype=np.float64).tolist())
    site.quat = rotation_to_quat(rot).tolist()
    site.size = [0.03, 0.03, 0.03]
    site.group = 5  # hidden in renders (groups >= 3 are off by default)
    return site


def render_markers(
    intrinsics: CameraIntrinsics,
    position_m: np.ndarray,
    rotation_cv: np.ndarray,
    points_m: np.ndarray,
    *,
    radius_m: float = 0.3,
    backend: str | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Render small spheres at world points and measure where the renderer drew them.

    The calibration check of this module: a camera built by :func:`add_camera` in an empty
    world, one sphere per point; each sphere's image centroid (from the segmentation, pixel
    centres at integers) is returned with the camera's pose as MuJoCo holds it, so the caller
    can compare with any projection model (the fuser's pinhole in the tests and benchmark).

    Args:
        intrinsics: the camera.
        position_m: (3,) camera position, world metres.
        rotation_cv: (3, 3) OpenCV sensor-to-world rotation.
        points_m: (N, 3) marker centres, world metres.
        radius_m: marker radius (a few pixels across gives sub-pixel centroids).
        backend: OpenGL backend (``scenes.render.select_backend``).

    Returns:
        ``(centroids_px (N, 2), rotation (3, 3), position_m (3,))``; a marker that is not
        visible gets NaN.
    """
    from scenes.render import SceneRenderer  # local: rendering is optional for this module

    k = intrinsics
    spec = mujoco.MjSpec()
    spec.visual.global_.offwidth, spec.visual.global_.offheight = k.width_px, k.height_px
    pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
    for i, p in enumerate(pts):
        spec.worldbody.add_geom(
            name=f"marker{i}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[radius_m, 0.0, 0.0],
            pos=p.tolist(),
            rgba=[1.0, 1.0, 1.0, 1.0],
        )
    add_camera(spec.worldbody, "cam", k, pos_m=position_m, rotation_cv=rotation_cv)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with SceneRenderer(model, k.width_px, k.height_px, backend=backend) as renderer:
        frame = renderer.render(data, "cam", rgb=False, segmentation=True)
    centroids = np.full((len(pts), 2), np.nan)
    ids = frame.geom_id
    for i in range(len(pts)):
        rows, cols = np.nonzero(ids == i)  # marker i is geom i (the only geoms)
        if rows.size:
            centroids[i] = cols.mean(), rows.mean()
    rot, pos = camera_pose_cv(data, 0)
    return centroids, rot, pos


def pixel_rays(intrinsics: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normalised image coordinates of the columns and rows, and each ray's length per depth.

    Returns:
        ``(xn, yn, norm)``: (W,) ``(u - cx) / fx``, (H,) ``(v - cy) / fy`` and (H, W)
        ``sqrt(1 + xn^2 + yn^2)`` (the distance along a pixel's ray per metre of depth),
        float32, read-only (cached per intrinsics).
    """
    return _pixel_rays(intrinsics)


@functools.lru_cache(maxsize=16)
def _pixel_rays(k: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    xn = ((np.arange(k.width_px) - k.cx_px) / k.fx_px).astype(np.float32)
    yn = ((np.arange(k.height_px) - k.cy_px) / k.fy_px).astype(np.float32)
    norm = np.sqrt(1.0 + xn[None, :] ** 2 + yn[:, None] ** 2).astype(np.float32)
    for a in (xn, yn, norm):
        a.setflags(write=False)
    return xn, yn, norm


def world_rays(intrinsics: CameraIntrinsics, rotation: np.ndarray) -> np.ndarray:
    """(H, W, 3) float32 unit ray directions of every pixel, world frame.

    Args:
        intrinsics: the camera.
        rotation: (3, 3) sensor-to-world rotation (OpenCV sensor axes, :func:`camera_pose_cv`).
    """
    xn, yn, norm = pixel_rays(intrinsics)
    rot = np.asarray(rotation, dtype=np.float32)
    d = (
        xn[None, :, None] * rot[:, 0]
        + yn[:, None, None] * rot[:, 1]
        + np.ones_like(norm)[..., None] * rot[:, 2]
    )
    return d / norm[..., None]


def back_project(
    depth_m: np.ndarray,
    rotation: np.ndarray,
    position_m: np.ndarray,
    intrinsics: CameraIntrinsics,
    rows: np.ndarray | None = None,
    cols: np.ndarray | None = None,
) -> np.ndarray:
    """World points seen by pixels: ``p = t + R d (K^-1 [u, v, 1])``.

    Args:
        depth_m: (H, W) depth along the optical axis, metres (the render's).
        rotation: (3, 3) sensor-to-world rotation (OpenCV sensor axes).
        position_m: (3,) sensor position, world metres.
        intrinsics: the camera that rendered ``depth_m``.
        rows: optional (N,) pixel rows; None: every pixel.
        cols: (N,) pixel columns, with ``rows``.

    Returns:
        (N, 3) float64 world points, or (H, W, 3) for every pixel (non-finite on the sky).

    Raises:
        CameraError: for a depth image that is not (H, W) of the intrinsics.
    """
    k = intrinsics
    depth = np.asarray(depth_m)
    if depth.shape != (k.height_px, k.width_px):
        raise CameraError(
            f"depth_m: shape {depth.shape} does not match the camera's "
            f"({k.height_px}, {k.width_px})"
        )
    xn, yn, _ = pixel_rays(k)
    rot = np.asarray(rotation, dtype=np.float64)
    pos = np.asarray(position_m, dtype=np.float64)
    if rows is None:
        d = depth.astype(np.float64)
        u, v = xn[None, :].astype(np.float64), yn[:, None].astype(np.float64)
    else:
        d = depth[rows, cols].astype(np.float64)
        u, v = xn[cols].astype(np.float64), yn[rows].astype(np.float64)
    with np.errstate(invalid="ignore"):  # sky (inf depth) gives non-finite points
        return np.stack(
            [pos[i] + d * (rot[i, 0] * u + rot[i, 1] * v + rot[i, 2]) for i in range(3)], axis=-1
        )
