"""Slow, obviously-correct reference implementations that the fast paths are tested against.

* :func:`fire_sensor_log_ratio_bruteforce`: eqs. (7)-(13) cell by cell over the *whole* grid
  with scalar maths, so it also checks that the fast path's footprint window misses nothing.
* :func:`camera_log_ratio_monte_carlo`: eq. (7) for a camera evaluated by Monte-Carlo
  integration: sample poses ``q_j ~ N(q, Sigma)`` and cell points uniformly over each cell (on
  the terrain plane, plus the DEM error), project each with eq. (14), look the pixel up, and
  average. It uses the same in-view rule, distance weighting and border reflection as the UT
  path, so the two differ only in how eq. (15)'s integral is evaluated.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from fusion.camera import CameraReading, camera_candidates, camera_log_ratio
from fusion.fire_sensor import FireSensorModel
from fusion.geometry import Pose
from fusion.image_expectation import reflect_into
from fusion.unscented import psd_sqrt


def fire_sensor_log_ratio_bruteforce(
    model: FireSensorModel,
    geometry,
    poses: Sequence[Pose],
    detected: bool,
) -> np.ndarray:
    """Eqs. (7)-(13) for every cell of the grid, one cell at a time: (ny, nx) float64."""
    ny, nx = geometry.shape
    out = np.zeros((ny, nx))
    th = math.radians(0.5 * model.h_aperture_deg)
    tv = math.radians(0.5 * model.v_aperture_deg)
    pe = model.edge_probability
    k = model.taper_exponent
    eps = model.epsilon
    for r in range(ny):
        for c in range(nx):
            x = geometry.origin_m[0] + (c + 0.5) * geometry.resolution_m
            y = geometry.origin_m[1] + (r + 0.5) * geometry.resolution_m
            cell = np.array([x, y, geometry.elevation_m[r, c]])
            lh = lnh = 0.0
            for pose in poses:
                xs, ys, zs = pose.rotation.T @ (cell - pose.position_m)
                conf = 0.0
                if zs > 0.0:
                    theta = abs(math.atan2(xs, zs)) / th
                    alpha = abs(math.atan2(ys, zs)) / tv
                    d2 = (xs * xs + ys * ys + zs * zs) / model.max_range_m**2
                    conf = (
                        max(0.0, 1.0 - theta ** (2 * k))
                        * max(0.0, 1.0 - alpha ** (2 * k))
                        * max(0.0, 1.0 - d2**k)
                    )
                p_d = min(max(pe + conf * (model.p_d - pe), eps), 1.0 - eps)
                p_f = min(max(pe + conf * (model.p_f - pe), eps), 1.0 - eps)
                lh += p_d if detected else 1.0 - p_d
                lnh += p_f if detected else 1.0 - p_f
            out[r, c] = math.log(lh) - math.log(lnh)
    return out


_HALTON_BASES = (2, 3, 5, 7, 11, 13, 17, 19)


def halton(n: int, dim: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` randomised Halton points in ``[0, 1)^dim`` (Cranley-Patterson random shift).

    The randomly shifted point set is an unbiased quasi-Monte-Carlo design: each coordinate is
    uniform, and its error for smooth or edge-like integrands shrinks faster than ``1/sqrt(n)``.
    """
    if not 1 <= dim <= len(_HALTON_BASES):
        raise ValueError(f"halton: dim must be in 1..{len(_HALTON_BASES)}, got {dim}")
    out = np.zeros((n, dim))
    for d, base in enumerate(_HALTON_BASES[:dim]):
        i, frac = np.arange(1, n + 1), 1.0 / base
        while np.any(i > 0):
            out[:, d] += frac * (i % base)
            i //= base
            frac /= base
    return np.mod(out + rng.random(dim), 1.0)


def _pose_normals(n: int, rng: np.random.Generator, sampler: str) -> tuple[np.ndarray, np.ndarray]:
    """(n, 6) standard normals for the pose and (n, 2) uniforms in [0, 1) for the cell offset."""
    if sampler == "halton":
        u = halton(n, 8, rng)
        radius = np.sqrt(-2.0 * np.log(np.maximum(1.0 - u[:, 0:6:2], 1e-300)))  # Box-Muller
        angle = 2.0 * np.pi * u[:, 1:6:2]
        normals = np.concatenate([radius * np.cos(angle), radius * np.sin(angle)], axis=1)
        return normals, u[:, 6:8]
    if sampler in ("random", "antithetic"):
        return rng.standard_normal((n, 6)), rng.random((n, 2))
    raise ValueError(f"sampler: {sampler!r} is not 'antithetic', 'random' or 'halton'")


def camera_fire_fraction_monte_carlo(
    reading: CameraReading,
    geometry,
    xyz_m: np.ndarray,
    flat_index: np.ndarray,
    window: tuple[slice, slice],
    n_samples: int,
    rng: np.random.Generator,
    sampler: str = "antithetic",
) -> np.ndarray:
    """Monte-Carlo estimate of the fire fraction ``f`` of cells (N,) (eq. 7 by sampling).

    Each sample draws a pose ``q ~ N(q_est, Sigma)`` shared by all cells and, per cell, a point
    uniform over the cell on its terrain plane plus the DEM error; the pixel it projects to is
    looked up (nearest pixel, mirrored at the borders). ``sampler`` chooses the design, all
    unbiased: ``"random"`` (independent samples), ``"antithetic"`` (mirrored pairs, pose error
    and cell offset negated; ``n_samples`` counts both members) or ``"halton"`` (randomised
    quasi-Monte-Carlo: shifted Halton points for the pose, through Box-Muller, and for the
    cell offsets, shifted independently per cell).
    """
    cam = reading.camera
    rows, cols = window
    gx, gy = geometry.elevation_gradient
    gx = gx[rows, cols].ravel()[flat_index]
    gy = gy[rows, cols].ravel()[flat_index]
    res = geometry.resolution_m
    n = xyz_m.shape[0]
    hits = np.zeros(n)
    count = np.zeros(n)
    sqrt_cov = psd_sqrt(reading.pose_covariance)
    normals, uniforms = _pose_normals(n_samples, rng, sampler)
    antithetic = sampler == "antithetic"
    cell_shift = rng.random((n, 2)) if sampler == "halton" else None
    img = reading.image
    delta, off, z_err = np.zeros(6), np.zeros((n, 2)), np.zeros(n)  # set at every even k
    for k in range(n_samples):
        if antithetic and k % 2 == 1:  # the mirrored partner of the previous draw
            delta, off, z_err = -delta, -off, -z_err
        else:
            delta = sqrt_cov @ normals[k]
            if cell_shift is None:
                off = rng.uniform(-0.5 * res, 0.5 * res, size=(n, 2))
            else:
                off = (np.mod(uniforms[k] + cell_shift, 1.0) - 0.5) * res
            z_err = rng.standard_normal(n)
        pose = reading.pose.perturbed(delta)
        dz = gx * off[:, 0] + gy * off[:, 1] + geometry.elevation_sigma_m * z_err
        pts = xyz_m + np.column_stack([off, dz])
        pc = pose.world_to_sensor(pts)
        front = pc[:, 2] > 0.0
        uv = cam.project(np.where(front[:, None], pc, 1.0))
        u_px = np.rint(reflect_into(uv[:, 0], cam.width)).astype(np.intp).clip(0, cam.width - 1)
        v_px = np.rint(reflect_into(uv[:, 1], cam.height)).astype(np.intp).clip(0, cam.height - 1)
        hits += np.where(front, img[v_px, u_px], 0.0)
        count += front
    return hits / np.maximum(count, 1.0)


def camera_log_ratio_monte_carlo(
    reading: CameraReading,
    geometry,
    n_samples: int,
    rng: np.random.Generator,
    sampler: str = "antithetic",
) -> tuple[tuple[slice, slice] | None, np.ndarray]:
    """Camera log likelihood ratio by Monte-Carlo integration of eq. (7).

    Returns:
        ``(window, values)``: the footprint window and its (h, w) float64 log ratios (0 where
        the image says nothing), comparable with :func:`fusion.camera.camera_increment`.
    """
    window, flat, xyz = camera_candidates(reading, geometry)
    if window is None:
        return None, np.zeros((0, 0))
    rows, cols = window
    h, w = rows.stop - rows.start, cols.stop - cols.start
    values = np.zeros(h * w)
    if flat.size:
        f = camera_fire_fraction_monte_carlo(
            reading, geometry, xyz, flat, window, n_samples, rng, sampler
        )
        dist = np.linalg.norm(xyz - reading.pose.position_m, axis=1)
        values[flat] = camera_log_ratio(reading.model, f, dist)
    return window, values.reshape(h, w)
