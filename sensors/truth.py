"""Ground truth of "fire in view": the one home of the rules that define P_D and P_F.

A sensor's detection probability is measured on the readings that have fire in view and its
false-alarm probability on those that do not (Table 1 of the paper: "with a large set of
images"). What "in view" means is decided here, from the world alone, never from what the
sensor under test reports about itself. ``scenarios.mission`` (a mission's sensor figures)
and ``scenarios.calibrate`` (``firebench calibrate``) both read these rules.

* **IR pixels** (:func:`ir_fire_pixels`): the hottest kinetic temperature within a pixel's
  footprint reaches :data:`BURNING_K` (flame or glowing embers; the IR chain computes that
  temperature from the world's surfaces and flames before any sensor effect).
* **Visual pixels** (:func:`visual_fire_pixels`): with MuJoCo's lit colours, the pixel shows
  a flame or ember geom; with the physical radiance pass, a flame at least half visible lies
  along the pixel's ray: its opacity times the transmittance of the smoke on the ray
  (:mod:`scenes.radiance`: a daylight camera cannot see the ember glow under the flames nor a
  flame behind dense smoke, and real annotations mark the flames one can see).
* **UV readings** (:func:`uv_fire_in_view`): a point of a burning fire's flames lies inside
  the sensor's field of view and range, and a ray from the sensor reaches it (only flames
  may lie in front). The points cover each flame tongue as the world places it (its axis
  and eight points around its rim at five heights up to its mean flame height, leaned with
  the wind): a flame partly in the field counts as in view. The detector's own ray fan and
  silhouette cone play no part.
* **The mixed-pixel halo** (:func:`halo`): pixels within :data:`HALO_PX` of a true fire pixel
  that are not one themselves; pixel-level figures leave them out (the optics blur a flame's
  radiance, orders of magnitude above the ground's, into its neighbours: they are neither
  fire nor background).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import mujoco
import numpy as np

__all__ = [
    "BURNING_K",
    "HALO_PX",
    "UVTruth",
    "halo",
    "ir_fire_pixels",
    "uv_fire_in_view",
    "visual_fire_pixels",
]

#: An IR pixel sees flame or embers when the hottest kinetic temperature in its footprint
#: reaches this: above any sunlit surface (< 340 K), hot distractors (engines, chimneys < 500 K)
#: and below glowing char (> 700 K) and flames (> 1000 K).
BURNING_K = 550.0
#: Width of the mixed-pixel band left out of pixel-level figures, pixels.
HALO_PX = 2
_FLAME_HEIGHTS = np.array([0.05, 0.25, 0.5, 0.75, 0.95])  # shares of a tongue's height
_RIM_POINTS = 8
_CAST_GROUPS = np.array([1, 1, 1, 0, 0, 0], np.uint8)  # solid geometry (smoke, group 3, is not)
_REACH_TOLERANCE_M = 0.05


def ir_fire_pixels(temperature_k: np.ndarray) -> np.ndarray:
    """(H, W) bool: IR pixels whose footprint's hottest kinetic temperature is burning."""
    return np.asarray(temperature_k) >= BURNING_K


def visual_fire_pixels(world, frame) -> np.ndarray:
    """(H, W) bool fire truth of a visual frame (module docstring).

    Args:
        world: the :class:`scenes.World` that rendered it.
        frame: a :class:`scenes.radiance.RadianceFrame` (its flames' opacity decides) or a
            :class:`scenes.render.Frame` with geom ids (flame and ember geoms).
    """
    truth = getattr(frame, "fire_truth", None)
    if truth is not None:
        return np.asarray(truth, bool)
    if frame.geom_id is None:
        raise ValueError("visual truth: the frame has no geom ids (render with segmentation)")
    return world.category_mask(frame.geom_id, "flame", "embers")


def halo(mask: np.ndarray) -> np.ndarray:
    """The mixed-pixel band around a truth mask (module docstring)."""
    size = 2 * HALO_PX + 1
    m = np.asarray(mask, bool)
    grown = cv2.dilate(m.astype(np.uint8), np.ones((size, size), np.uint8)) > 0
    return grown & ~m


@dataclass(frozen=True)
class UVTruth:
    """Whether a UV reading has fire in view.

    Attributes:
        in_view: some burning fire's flame is in the field of view, within range and seen.
        range_m: distance to the nearest such flame point, metres (None when none is).
        fire_ids: the fires in view.
    """

    in_view: bool
    range_m: float | None
    fire_ids: tuple[str, ...]


def uv_fire_in_view(world, vehicle: str, model) -> UVTruth:
    """Ground truth of one UV reading of ``vehicle`` now (module docstring).

    Args:
        world: a :class:`scenes.World` (kinematics current).
        vehicle: the vehicle carrying the UV sensor.
        model: its :class:`sensors.uv.UVDetectorModel` (apertures and range left open come
            from the vehicle's mount, as the detector takes them).
    """
    from scenes.radiance import fire_tongues

    model = model.with_mount(world.uv_mount(vehicle))
    pose = world.sensor_pose_true(vehicle, "uv")
    rot, origin = pose.rotation, pose.position_m
    tan_x = math.tan(math.radians(0.5 * model.aperture_x_deg))
    tan_y = math.tan(math.radians(0.5 * model.aperture_y_deg))
    range_m = float(model.range_m)
    m, d = world.model, world.data
    own = set(int(g) for g in world.vehicles[vehicle].body_geom_ids())
    flames = set()
    for f in world.fires:
        for kind in ("core", "flame", "tip", "ember"):
            flames.update(int(g) for g in f.geom_ids(kind))
    ang = 2.0 * math.pi * np.arange(_RIM_POINTS) / _RIM_POINTS
    ring = np.concatenate([np.zeros((1, 2)), np.stack([np.cos(ang), np.sin(ang)], 1)])
    best: float | None = None
    seen: list[str] = []
    for fire in world.fires:
        tongues, _ = fire_tongues(fire, world.time_s)
        if not tongues:
            continue
        pts = []
        for tg in tongues:
            z = _FLAME_HEIGHTS * tg.height_m
            axis = tg.base_m[None, :] + np.stack([tg.lean[0] * z, tg.lean[1] * z, z], 1)
            rim = np.concatenate([tg.radius_m * ring, np.zeros((ring.shape[0], 1))], 1)
            pts.append((axis[:, None, :] + rim[None, :, :]).reshape(-1, 3))
        rel = np.concatenate(pts) - origin[None, :]
        local = rel @ rot  # sensor axes (rot: sensor -> world)
        dist = np.linalg.norm(rel, axis=1)
        inside = (
            (local[:, 2] > 0.0)
            & (np.abs(local[:, 0]) <= tan_x * local[:, 2])
            & (np.abs(local[:, 1]) <= tan_y * local[:, 2])
            & (dist <= range_m)
        )
        for i in np.flatnonzero(inside)[np.argsort(dist[inside])]:  # nearest first
            if _reaches(m, d, origin, rel[i] / dist[i], float(dist[i]), own, flames):
                seen.append(fire.config.fire_id)
                best = float(dist[i]) if best is None else min(best, float(dist[i]))
                break
    return UVTruth(bool(seen), best, tuple(seen))


def _reaches(m, d, origin, direction, dist, own: set[int], flames: set[int]) -> bool:
    """Whether a ray from ``origin`` meets only the vehicle's own body or flames before ``dist``."""
    start = np.asarray(origin, np.float64).copy()
    travelled = 0.0
    geomid = np.zeros(1, np.int32)
    for _ in range(16):  # step past the vehicle's own geoms and the flames in front
        hit = mujoco.mj_ray(m, d, start, direction, _CAST_GROUPS, 1, -1, geomid)
        g = int(geomid[0])
        if hit < 0 or travelled + hit >= dist - _REACH_TOLERANCE_M:
            return True
        if g not in own and g not in flames:
            return False
        step = hit + 1e-3
        travelled += step
        start = start + direction * step
    return False
