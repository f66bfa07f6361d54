"""Gaussian-weighted fire fraction (eq. 15's sum) against exact references."""

import math

import numpy as np
import pytest

from fusion import GaussianImageExpectation


def phi(x):
    return 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))


@pytest.mark.parametrize("sigma", [0.4, 1.5, 3.0, 7.0, 15.0])
@pytest.mark.parametrize("offset", [-2.0, -0.3, 0.0, 1.1, 4.0])
def test_half_plane_is_a_normal_cdf(sigma, offset):
    img = np.zeros((200, 300), dtype=bool)
    img[:, :150] = True  # fire left of the pixel edge at u = 149.5
    edge = 149.5
    mean = np.array([[edge + offset * sigma, 100.0]])
    cov = np.array([[[sigma**2, 0.0], [0.0, (0.7 * sigma) ** 2]]])
    f = GaussianImageExpectation(img).expect(mean, cov)[0]
    assert f == pytest.approx(1.0 - phi(offset), abs=0.012)


def test_rotated_gaussians_match_exact_pixel_sum():
    """Eq. (15) literally: sum over pixels of s(m) times the Gaussian mass of pixel m."""
    rng = np.random.default_rng(5)
    img = np.zeros((90, 120), dtype=bool)
    yy, xx = np.mgrid[0:90, 0:120]
    img |= (xx - 50) ** 2 + (yy - 40) ** 2 < 12**2
    img |= rng.random(img.shape) < 0.05
    means = np.column_stack([rng.uniform(20, 100, 40), rng.uniform(15, 75, 40)])
    covs = []
    for _ in range(40):
        a = rng.uniform(0.5, 9.0)
        b = rng.uniform(0.3, 1.0) * a
        t = rng.uniform(0, np.pi)
        r = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
        covs.append(r @ np.diag([a * a, b * b]) @ r.T)
    covs = np.array(covs)
    got = GaussianImageExpectation(img).expect(means, covs)
    # exact: integrate the Gaussian over each pixel square on a fine sub-grid (0.1 px)
    sub = (np.arange(10) + 0.5) / 10 - 0.5
    shape = (*img.shape, 10, 10)
    fine_u = np.broadcast_to(xx[..., None, None] + sub[:, None], shape).reshape(-1)
    fine_v = np.broadcast_to(yy[..., None, None] + sub[None, :], shape).reshape(-1)
    s_fine = np.repeat(img.reshape(-1), 100)
    for i in range(40):
        d = np.stack([fine_u - means[i, 0], fine_v - means[i, 1]], 1)
        inv = np.linalg.inv(covs[i])
        w = np.exp(-0.5 * np.einsum("ni,ij,nj->n", d, inv, d))
        exact = float(np.sum(w * s_fine) / np.sum(w))
        assert got[i] == pytest.approx(exact, abs=0.02), i


def test_empty_and_full_images():
    mean = np.array([[10.0, 10.0], [40.0, 30.0]])
    cov = np.array([np.eye(2) * 4.0] * 2)
    assert np.all(GaussianImageExpectation(np.zeros((50, 60), bool)).expect(mean, cov) == 0.0)
    assert np.all(GaussianImageExpectation(np.ones((50, 60), bool)).expect(mean, cov) == 1.0)


def test_border_is_mirrored():
    img = np.zeros((40, 40), dtype=bool)
    img[:, :3] = True  # a strip along the left border
    f = GaussianImageExpectation(img).expect(np.array([[0.0, 20.0]]), np.array([np.eye(2) * 9.0]))
    # mirrored, the strip is 6 px wide around u = -0.5: mass within [-3.5, 2.5] of N(0, 3^2)
    assert f[0] == pytest.approx(phi(2.5 / 3.0) - phi(-3.5 / 3.0), abs=0.015)
