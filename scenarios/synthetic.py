"""Synthetic binary sensor readings from a ground truth of fire disks on a DEM.

This is the fuser's stand-in world until the rendered sensors (``scenes``, ``sensors``) take
over: the fire sensor fires with the calibrated ``P_D(x)`` / ``P_F`` of its own model evaluated
at the *true* pose, and a camera image is the ray-cast footprint of the fires, seen from the
*true* pose, with spatially correlated segmentation errors (misses and false blobs) at the
calibrated pixel rates. The fuser only ever receives the *estimated* poses.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from fusion import (
    CameraSensorModel,
    FireSensorModel,
    GridGeometry,
    PinholeCamera,
    Pose,
    sample_elevation,
)
from fusion.fire_sensor import confidence, detection_probabilities

_NOISE_BLOB_PX = 3.0  # correlation length of segmentation errors, pixels
_RAY_ITERATIONS = 12  # fixed-point steps of the terrain ray cast


@dataclass(frozen=True)
class FireDisk:
    """A burning disk on the ground: centre ``(x, y)`` world metres and radius, metres."""

    x_m: float
    y_m: float
    radius_m: float


def fire_cells(geometry: GridGeometry, fires: Sequence[FireDisk]) -> np.ndarray:
    """(ny, nx) bool: cells whose centre lies in a fire (the rasterised ground truth)."""
    xy = geometry.cell_xy()
    out = np.zeros(geometry.shape, dtype=bool)
    for f in fires:
        out |= np.hypot(xy[..., 0] - f.x_m, xy[..., 1] - f.y_m) <= max(
            f.radius_m, 0.5 * geometry.resolution_m
        )
    return out


def simulate_fire_sensor(
    model: FireSensorModel,
    true_pose: Pose,
    geometry: GridGeometry,
    truth: np.ndarray,
    rng: np.random.Generator,
) -> bool:
    """One thresholded fire-sensor reading, positive with ``max(P_F, max_i P_D(x_i))``.

    The maximum runs over the fire cells ``i``, with ``P_D(x)`` at the *true* pose.
    """
    idx = np.flatnonzero(truth)
    p = model.p_f
    if idx.size:
        xyz = geometry.cell_xyz().reshape(-1, 3)[idx]
        p_d, _ = detection_probabilities(model, confidence(model, true_pose.world_to_sensor(xyz)))
        p = max(p, float(p_d.max()))
    return bool(rng.random() < p)


def ground_points(camera: PinholeCamera, pose: Pose, geometry: GridGeometry) -> np.ndarray:
    """World points where each pixel's ray meets the terrain: (H, W, 3); NaN for sky.

    Fixed-point iteration on the ray parameter against the DEM (converges for the gentle
    slopes of the synthetic fields used here).
    """
    u, v = np.meshgrid(np.arange(camera.width), np.arange(camera.height))
    d = np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, np.ones(u.shape)], -1)
    dw = d @ pose.rotation.T
    c = pose.position_m
    down = dw[..., 2] < -1e-6
    z_ground = np.full(u.shape, float(np.mean(geometry.elevation_m)))
    t = np.where(down, (z_ground - c[2]) / np.where(down, dw[..., 2], -1.0), np.nan)
    ny, nx = geometry.shape
    origin = geometry.origin_m
    for _ in range(_RAY_ITERATIONS):
        xy = c[:2] + t[..., None] * dw[..., :2]
        z_ground = sample_elevation(geometry.elevation_m, origin, geometry.resolution_m, xy)
        t = np.where(down, (z_ground - c[2]) / np.where(down, dw[..., 2], -1.0), np.nan)
    pts = c + t[..., None] * dw
    x0, y0 = origin
    outside = (
        (pts[..., 0] < x0)
        | (pts[..., 0] > x0 + nx * geometry.resolution_m)
        | (pts[..., 1] < y0)
        | (pts[..., 1] > y0 + ny * geometry.resolution_m)
    )
    pts[~down | outside] = np.nan
    return pts


def _correlated_mask(
    shape: tuple[int, int], fraction: float, rng: np.random.Generator
) -> np.ndarray:
    """A blobby random mask covering about ``fraction`` of the pixels."""
    if fraction <= 0.0:
        return np.zeros(shape, dtype=bool)
    if fraction >= 1.0:
        return np.ones(shape, dtype=bool)
    field = cv2.GaussianBlur(rng.standard_normal(shape).astype(np.float32), (0, 0), _NOISE_BLOB_PX)
    return field > np.quantile(field, 1.0 - fraction)


def render_segmentation(
    camera: PinholeCamera,
    true_pose: Pose,
    geometry: GridGeometry,
    fires: Sequence[FireDisk],
    model: CameraSensorModel,
    rng: np.random.Generator,
) -> np.ndarray:
    """A binary fire segmentation as a camera at ``true_pose`` would produce: (H, W) bool."""
    pts = ground_points(camera, true_pose, geometry)
    fire = np.zeros((camera.height, camera.width), dtype=bool)
    for f in fires:
        with np.errstate(invalid="ignore"):
            fire |= np.hypot(pts[..., 0] - f.x_m, pts[..., 1] - f.y_m) <= f.radius_m
    kept = fire & ~_correlated_mask(fire.shape, 1.0 - model.p_d, rng)
    false = ~fire & _correlated_mask(fire.shape, model.p_f, rng)
    return kept | false
