"""Line-of-sight visibility over the DEM: analytic shadows and an exact reference."""

import math

import numpy as np
import pytest

from fusion import FusionInputError, GridGeometry
from fusion.occlusion import terrain_visibility


def _ridge(height=10.0, x_ridge=50.0):
    """A flat 120 m x 40 m field (1 m cells) with a 2 m thick wall along y at ``x_ridge``."""
    z = np.zeros((40, 120))
    z[:, int(x_ridge) : int(x_ridge) + 2] = height
    return GridGeometry((0.0, 0.0), 1.0, z)


def _exact(geometry, eye, clearance=1.0, step=0.25):
    """Per-cell line test on the grid's own cells, finely sampled (the reference)."""
    z = geometry.elevation_m
    ny, nx = z.shape
    out = np.ones((ny, nx), bool)
    for r in range(ny):
        for c in range(nx):
            tx, ty = c + 0.5, r + 0.5
            tz = z[r, c] + clearance
            d = math.hypot(tx - eye[0], ty - eye[1])
            for s in np.arange(step, d - 1.5, step):
                f = s / d
                px, py = eye[0] + f * (tx - eye[0]), eye[1] + f * (ty - eye[1])
                pc, pr = int(px), int(py)
                if 0 <= pc < nx and 0 <= pr < ny and z[pr, pc] > eye[2] + f * (tz - eye[2]):
                    out[r, c] = False
                    break
    return out


def test_flat_ground_is_all_visible():
    geo = GridGeometry.flat((0.0, 0.0), 1.0, (30, 50))
    assert terrain_visibility(geo, np.array([25.0, 15.0, 20.0])).all()


def test_a_ridge_casts_its_analytic_shadow():
    """Eye 30 m before a 10 m wall at height h: the line over the wall's far top edge
    (x = 52, z = 10) reaches the clearance height 1 m at ``x = 52 + 9 (52 - 20) / (h - 10)``."""
    geo = _ridge()
    for h in (40.0, 100.0):
        vis = terrain_visibility(geo, np.array([20.0, 20.0, h]), lattice_m=1.0)
        x_end = 52.0 + 9.0 * 32.0 / (h - 10.0)
        row = vis[20]
        xs = np.arange(120) + 0.5
        assert row[xs < 49].all()  # before the wall
        assert not row[(xs > 53) & (xs < x_end - 1.5)].any()  # in its shadow
        assert row[xs > x_end + 1.5].all()  # beyond the shadow
    # an eye below the wall's top sees nothing behind it
    low = terrain_visibility(geo, np.array([20.0, 20.0, 5.0]), lattice_m=1.0)
    assert not low[20, 54:].any()


def test_agrees_with_the_exact_line_test_on_rough_terrain():
    rng = np.random.default_rng(3)
    spec = rng.normal(size=(48, 64)) + 1j * rng.normal(size=(48, 64))
    ky, kx = np.meshgrid(np.fft.fftfreq(48), np.fft.fftfreq(64), indexing="ij")
    k = np.hypot(kx, ky)
    k[0, 0] = 1.0
    z = np.real(np.fft.ifft2(spec / k**2))
    z = 15.0 * (z - z.min()) / (z.max() - z.min())
    geo = GridGeometry((0.0, 0.0), 1.0, z)
    eye = np.array([5.0, 24.0, z.max() + 4.0])
    ref = _exact(geo, eye)
    got = terrain_visibility(geo, eye, lattice_m=1.0)
    assert (~ref).sum() > 200  # the terrain does hide a good part of the field
    assert np.mean(got == ref) > 0.97
    coarse = terrain_visibility(geo, eye, lattice_m=2.0)
    assert np.mean(coarse == ref) > 0.93


def test_radius_and_bad_input():
    geo = _ridge()
    vis = terrain_visibility(geo, np.array([20.0, 20.0, 5.0]), radius_m=40.0, lattice_m=1.0)
    assert vis[20, 80:].all()  # beyond the radius: untested, visible
    assert not vis[20, 54:59].any()
    with pytest.raises(FusionInputError, match=r"occlusion\.eye_m"):
        terrain_visibility(geo, np.array([0.0, np.nan, 1.0]))
    with pytest.raises(FusionInputError, match=r"occlusion\.lattice_m"):
        terrain_visibility(geo, np.zeros(3), lattice_m=0.0)
