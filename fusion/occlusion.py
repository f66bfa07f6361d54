"""Which grid cells a camera can see over the terrain: a line-of-sight test on the DEM.

The camera likelihood (eq. 15, :mod:`fusion.camera`) updates every cell whose centre projects
into the image. On hilly ground some of those cells lie behind a ridge: the image cannot show
them, so a pixel without fire there says nothing about them, and treating them as seen would
lower a hidden fire's probability. The fuser knows the DEM (the grid's cell elevations), so it
can tell: a cell is visible when the straight line from the camera to a point
``clearance_m`` above the cell's centre stays above the terrain.

:func:`terrain_visibility` tests that line on a coarser lattice of the grid (blocks of about
``lattice_m``, their mean elevation), sampling each line once per lattice cell and leaving out
the last one and a half lattice cells before its target (the target's own slope must not hide
it), then gives every grid cell its block's answer. Cells farther than ``radius_m`` from the
camera (horizontally), and samples outside the grid, are taken as visible and not occluding:
beyond the grid the fuser knows no terrain. The result is approximate at the scale of a lattice
cell (tested against an exact per-cell line test: more than 97 % of cells agree on fractal
terrain, the rest lie on shadow edges).
"""

from __future__ import annotations

import math

import numpy as np

from fusion._validation import finite_array, positive


def terrain_visibility(
    geometry,
    eye_m: np.ndarray,
    *,
    radius_m: float = 250.0,
    lattice_m: float = 2.0,
    clearance_m: float = 1.0,
) -> np.ndarray:
    """(ny, nx) bool: True where the line from ``eye_m`` to the cell clears the terrain.

    Args:
        geometry: the grid (:class:`fusion.GridGeometry`): origin, resolution, elevations.
        eye_m: (3,) camera position, world metres.
        radius_m: cells farther than this horizontally are returned visible (not tested).
        lattice_m: side of the blocks the test runs on, metres (at least one grid cell).
        clearance_m: height above a cell's centre that the line aims at, metres (a flame or
            a bush top stands above the ground; also absorbs the DEM's own error).

    Returns:
        (ny, nx) bool visibility mask.

    Raises:
        FusionInputError: on a bad eye or parameter.
    """
    eye = finite_array("occlusion.eye_m", eye_m, (3,))
    radius = positive("occlusion.radius_m", radius_m)
    lattice = positive("occlusion.lattice_m", lattice_m)
    clearance = positive("occlusion.clearance_m", clearance_m, allow_zero=True)
    res = float(geometry.resolution_m)
    z = np.asarray(geometry.elevation_m, dtype=np.float64)
    ny, nx = z.shape
    f = max(1, round(lattice / res))
    # block means on the coarse lattice (edge blocks may be partial)
    cy, cx = -(-ny // f), -(-nx // f)
    pad = np.full((cy * f, cx * f), np.nan)
    pad[:ny, :nx] = z
    blocks = np.nanmean(pad.reshape(cy, f, cx, f), axis=(1, 3))
    step = f * res
    x0, y0 = geometry.origin_m
    bx = x0 + (np.arange(cx) + 0.5) * step  # block centres
    by = y0 + (np.arange(cy) + 0.5) * step
    gx, gy = np.meshgrid(bx, by)
    dx, dy = gx - eye[0], gy - eye[1]
    dist = np.hypot(dx, dy)
    visible = np.ones((cy, cx), dtype=bool)
    test = dist <= radius
    rows, cols = np.nonzero(test)
    if rows.size:
        tz = blocks[rows, cols] + clearance
        d = dist[rows, cols]
        ex, ey, ez = eye
        tx, ty = gx[rows, cols], gy[rows, cols]
        alive = np.ones(rows.size, dtype=bool)
        n_steps = math.ceil(float(d.max()) / step)
        for k in range(1, n_steps):
            s = k * step  # metres from the eye along the ground
            active = alive & (s < d - 1.5 * step)
            if not active.any():
                continue
            idx = np.flatnonzero(active)
            frac = s / d[idx]
            px = ex + frac * (tx[idx] - ex)
            py = ey + frac * (ty[idx] - ey)
            pz = ez + frac * (tz[idx] - ez)
            c = np.floor((px - x0) / step).astype(np.int64)
            r = np.floor((py - y0) / step).astype(np.int64)
            inside = (c >= 0) & (c < cx) & (r >= 0) & (r < cy)
            hit = np.zeros(idx.size, dtype=bool)
            hit[inside] = blocks[r[inside], c[inside]] > pz[inside]
            alive[idx[hit]] = False
        visible[rows, cols] = alive
    return np.repeat(np.repeat(visible, f, axis=0), f, axis=1)[:ny, :nx]
