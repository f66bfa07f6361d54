"""Eq. (7) for a camera by brute-force Monte-Carlo, written apart from the fast path.

The fast path (:func:`fusion.camera.camera_increment`) propagates the pose and cell
uncertainty with the Unscented Transform, integrates the binary image under each pixel
Gaussian in a scale space, and turns the fire fraction into a likelihood ratio. This module
evaluates the same integrals by sampling, sharing none of that code: its own cell centres and
in-view rule, its own pose sampling and rotation exponential, its own projection, nearest-pixel
lookup, distance taper and likelihood formulas. Only the *definitions* are common (pose
convention of :mod:`fusion.geometry`: world-to-sensor ``(x - t) R``, perturbation
``R' = Exp(dtheta) R``, ``t' = t + dt``; the cell as a uniform square on its terrain plane
plus the DEM error; eqs. (8)-(13) for the rates).

For each sample ``k`` a pose ``q_k ~ N(q, Sigma)`` is shared by all cells and each cell draws
its own point; the point's pixel is the nearest pixel centre. Then

* ``"marginal"`` (eq. 7 exactly, under the image model of :mod:`fusion.camera`): the mean
  over samples of the per-pixel ratio ``rho = P_D / P_F`` on fire pixels and
  ``(1 - P_D) / (1 - P_F)`` elsewhere; a sample that lands off the image (or behind the
  camera) sees nothing of the cell and contributes ``rho = 1``;
* ``"paper"`` (eq. 15 as written, evaluated by sampling): the ratio of the mean likelihoods
  ``P_D s + (1 - P_D)(1 - s)`` and ``P_F s + (1 - P_F)(1 - s)`` over the samples on the image.

The fast path mirrors the image at its border where this reference says "unobserved", so the
two are compared on :attr:`MonteCarloEq7.interior` cells, whose samples all landed on the image.
Standard errors are the delta method on the binomial count of fire samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_CHUNK = 32  # samples per vectorised step


@dataclass(frozen=True, eq=False)
class MonteCarloEq7:
    """Result of :func:`camera_eq7_monte_carlo` over the whole grid, (ny, nx) arrays.

    Attributes:
        log_ratio: float64 log likelihood ratio; 0 where the cell is not considered.
        std_error: float64 standard error of ``log_ratio`` (batch means).
        considered: bool, cells the reference updates (nominal projection on the image, in
            front of the camera beyond ``near_m``, within range, visible).
        interior: bool, considered cells whose samples all landed on the image.
        n_samples: pose samples drawn.
        fire_fraction: float64, the fraction of a cell's on-image samples that hit fire.
    """

    log_ratio: np.ndarray
    std_error: np.ndarray
    considered: np.ndarray
    interior: np.ndarray
    n_samples: int
    fire_fraction: np.ndarray


def _rotation_exp(w: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of rotation vectors (n, 3), by the matrix series' closed form."""
    out = np.empty((w.shape[0], 3, 3))
    for k, v in enumerate(w):
        angle = float(np.sqrt(v @ v))
        if angle == 0.0:
            out[k] = np.eye(3)
            continue
        axis = v / angle
        cross = np.array(
            [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]
        )
        out[k] = np.eye(3) + np.sin(angle) * cross + (1.0 - np.cos(angle)) * (cross @ cross)
    return out


def _covariance_root(cov: np.ndarray) -> np.ndarray:
    """``L`` with ``L L^T = cov`` for a PSD matrix (eigen-decomposition, so singular is fine)."""
    w, v = np.linalg.eigh(0.5 * (cov + cov.T))
    return v * np.sqrt(np.clip(w, 0.0, None))


def _rates(model, distance_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``P_D(d)``, ``P_F(d)`` of eqs. (8)-(9) with the camera's distance-only taper."""
    edge = model.p_f if model.p_edge is None else model.p_edge
    conf = 1.0 - (distance_m / model.range_m) ** (2.0 * model.taper_exponent)
    conf = np.minimum(np.maximum(conf, 0.0), 1.0)
    lo, hi = model.epsilon, 1.0 - model.epsilon
    p_d = np.minimum(np.maximum(edge + conf * (model.p_d - edge), lo), hi)
    p_f = np.minimum(np.maximum(edge + conf * (model.p_f - edge), lo), hi)
    return p_d, p_f


def _considered_cells(reading, geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat indices of the cells the reading informs, their centres (N, 3), distances (N,)."""
    ny, nx = geometry.shape
    res = geometry.resolution_m
    cols, rows = np.meshgrid(np.arange(nx), np.arange(ny))
    centres = np.column_stack(
        [
            (geometry.origin_m[0] + (cols + 0.5) * res).ravel(),
            (geometry.origin_m[1] + (rows + 0.5) * res).ravel(),
            np.asarray(geometry.elevation_m, dtype=np.float64).ravel(),
        ]
    )
    cam, model = reading.camera, reading.model
    rel = centres - reading.pose.position_m
    local = rel @ reading.pose.rotation
    depth = local[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = cam.fx * local[:, 0] / depth + cam.cx
        v = cam.fy * local[:, 1] / depth + cam.cy
    dist = np.sqrt(np.sum(rel * rel, axis=1))
    keep = (depth > model.near_m) & (dist < model.range_m)
    keep &= (u >= -0.5) & (u < cam.width - 0.5) & (v >= -0.5) & (v < cam.height - 0.5)
    if reading.visibility is not None:
        keep &= np.asarray(reading.visibility).ravel()
    if reading.depth_m is not None:
        idx = np.flatnonzero(keep)
        ui = np.clip(np.floor(u[idx] + 0.5).astype(int), 0, cam.width - 1)
        vi = np.clip(np.floor(v[idx] + 0.5).astype(int), 0, cam.height - 1)
        hidden = depth[idx] > reading.depth_m[vi, ui] + reading.depth_tolerance_m
        keep[idx[hidden]] = False
    idx = np.flatnonzero(keep)
    return idx, centres[idx], dist[idx]


def camera_eq7_monte_carlo(
    reading,
    geometry,
    n_samples: int,
    rng: np.random.Generator,
    likelihood: str | None = None,
    cells: np.ndarray | None = None,
) -> MonteCarloEq7:
    """Monte-Carlo evaluation of a camera reading's likelihood ratio (module docstring).

    The rates of eqs. (8)-(9) depend on the nominal distance only, so each estimator is a
    function of the per-cell counts: ``n`` samples, ``n_on`` of them on the image, ``k`` of
    those on a fire pixel. With ``f = k / n_on``:

    * marginal: ``Lambda = (k rho1 + (n_on - k) rho0 + (n - n_on)) / n``;
    * paper: ``Lambda = (P_D f + (1 - P_D)(1 - f)) / (P_F f + (1 - P_F)(1 - f))``.

    The standard error is the delta method on the binomial ``f``, with ``f (1 - f)`` floored
    at ``(1 - 1 / n_on) / n_on`` (the variance of one hit in ``n_on``) so that a cell whose
    samples never hit fire is not given zero error.

    Args:
        reading: a :class:`fusion.CameraReading` (its image, intrinsics, pose estimate and
            covariance, and sensor model are read as data).
        geometry: the grid's :class:`fusion.GridGeometry`.
        n_samples: pose samples (>= 1).
        rng: random stream.
        likelihood: ``"marginal"`` or ``"paper"``; None takes ``reading.model.likelihood``.
        cells: optional (ny, nx) bool mask restricting the cells evaluated (the others are
            left out of ``considered``).
    """
    lik = reading.model.likelihood if likelihood is None else likelihood
    if lik not in ("marginal", "paper"):
        raise ValueError(f"likelihood: {lik!r} is not 'marginal' or 'paper'")
    if int(n_samples) < 1:
        raise ValueError(f"n_samples: {n_samples} must be >= 1")
    ny, nx = geometry.shape
    idx, centres, dist = _considered_cells(reading, geometry)
    if cells is not None:
        sel = np.asarray(cells, bool).ravel()[idx]
        idx, centres, dist = idx[sel], centres[sel], dist[sel]
    hits, on = _count_fire_samples(reading, geometry, idx, centres, int(n_samples), rng)
    p_d, p_f = _rates(reading.model, dist)
    n = float(n_samples)
    f = np.where(on > 0, hits / np.maximum(on, 1.0), 0.0)
    spread = np.maximum(f * (1.0 - f), (1.0 - 1.0 / np.maximum(on, 1.0)) / np.maximum(on, 1.0))
    se_f = np.sqrt(spread / np.maximum(on, 1.0))
    if lik == "marginal":
        rho1, rho0 = p_d / p_f, (1.0 - p_d) / (1.0 - p_f)
        ratio = (hits * rho1 + (on - hits) * rho0 + (n - on)) / n
        slope = (on / n) * (rho1 - rho0) / ratio  # d log(Lambda) / d f
        log_ratio = np.log(ratio)
    else:
        like_h = p_d * f + (1.0 - p_d) * (1.0 - f)
        like_nh = p_f * f + (1.0 - p_f) * (1.0 - f)
        slope = (2.0 * p_d - 1.0) / like_h - (2.0 * p_f - 1.0) / like_nh
        log_ratio = np.where(on > 0, np.log(like_h / like_nh), 0.0)
    out = np.zeros((4, ny * nx))
    out[0, idx] = log_ratio
    out[1, idx] = np.abs(slope) * se_f
    out[2, idx] = 1.0
    out[3, idx] = on == n
    shape = (ny, nx)
    return MonteCarloEq7(
        out[0].reshape(shape),
        out[1].reshape(shape),
        out[2].reshape(shape) > 0,
        out[3].reshape(shape) > 0,
        int(n_samples),
        _scatter(f, idx, ny * nx).reshape(shape),
    )


def _scatter(values: np.ndarray, idx: np.ndarray, size: int) -> np.ndarray:
    out = np.zeros(size)
    out[idx] = values
    return out


def _count_fire_samples(
    reading, geometry, idx: np.ndarray, centres: np.ndarray, n_samples: int, rng
) -> tuple[np.ndarray, np.ndarray]:
    """Per cell: samples on a fire pixel, and samples on the image (nearest pixel)."""
    n = idx.size
    ny, nx = geometry.shape
    cam = reading.camera
    image = np.asarray(reading.image, bool)
    z = np.asarray(geometry.elevation_m, dtype=np.float64)
    res = geometry.resolution_m
    gy_full = np.gradient(z, res, axis=0) if ny > 1 else np.zeros_like(z)
    gx_full = np.gradient(z, res, axis=1) if nx > 1 else np.zeros_like(z)
    gx, gy = gx_full.ravel()[idx], gy_full.ravel()[idx]
    root = _covariance_root(np.asarray(reading.pose_covariance, dtype=np.float64))
    hits, on = np.zeros(n), np.zeros(n)
    done = 0
    while done < n_samples:
        m = min(_CHUNK, n_samples - done)
        delta = rng.standard_normal((m, 6)) @ root.T
        rots = _rotation_exp(delta[:, 3:]) @ reading.pose.rotation  # (m, 3, 3)
        pos = reading.pose.position_m + delta[:, :3]  # (m, 3)
        off = rng.uniform(-0.5 * res, 0.5 * res, size=(m, n, 2))
        dz = gx * off[..., 0] + gy * off[..., 1]
        dz = dz + geometry.elevation_sigma_m * rng.standard_normal((m, n))
        pts = centres[None] + np.concatenate([off, dz[..., None]], axis=2)  # (m, n, 3)
        local = np.einsum("mnj,mjk->mnk", pts - pos[:, None, :], rots)
        depth = local[..., 2]
        front = depth > 0.0
        safe = np.where(front, depth, 1.0)
        ui = np.floor(cam.fx * local[..., 0] / safe + cam.cx + 0.5)
        vi = np.floor(cam.fy * local[..., 1] / safe + cam.cy + 0.5)
        inside = front & (ui >= 0) & (ui < cam.width) & (vi >= 0) & (vi < cam.height)
        s = np.zeros((m, n))
        s[inside] = image[vi[inside].astype(int), ui[inside].astype(int)]
        hits += s.sum(axis=0)
        on += inside.sum(axis=0)
        done += m
    return hits, on
