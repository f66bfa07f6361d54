"""The Unscented Transform: exactness on linear and quadratic maps, PSD square roots."""

import numpy as np
import pytest

from fusion import FusionInputError, sigma_points, unscented_transform
from fusion.unscented import psd_sqrt


def test_linear_map_is_exact():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(4, 6))
    b = rng.normal(size=4)
    m = rng.normal(size=6)
    s = rng.normal(size=(6, 6))
    p = s @ s.T
    mu, cov = unscented_transform(lambda x: x @ a.T + b, m, p)
    np.testing.assert_allclose(mu, a @ m + b, atol=1e-10)
    np.testing.assert_allclose(cov, a @ p @ a.T, atol=1e-9)


def test_quadratic_mean_is_exact():
    # E[x^T Q x] = m^T Q m + tr(Q P) for any Gaussian
    rng = np.random.default_rng(1)
    q = rng.normal(size=(3, 3))
    q = q + q.T
    m = rng.normal(size=3)
    p = np.diag([0.5, 2.0, 0.1])
    mu, _ = unscented_transform(lambda x: np.einsum("ni,ij,nj->n", x, q, x)[:, None], m, p)
    assert mu[0] == pytest.approx(m @ q @ m + np.trace(q @ p), rel=1e-10)


def test_sigma_points_of_singular_covariance():
    p = np.diag([1.0, 0.0, 4.0])
    pts, w = sigma_points(np.zeros(3), p)
    assert w.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(pts[:, 1], 0.0, atol=1e-12)
    s = psd_sqrt(p)
    np.testing.assert_allclose(s @ s.T, p, atol=1e-12)


def test_bad_kappa_and_covariance():
    with pytest.raises(FusionInputError, match="kappa"):
        sigma_points(np.zeros(2), np.eye(2), kappa=-2.0)
    with pytest.raises(FusionInputError, match="positive semi-definite"):
        sigma_points(np.zeros(2), -np.eye(2))
