"""The Unscented Transform (Julier and Uhlmann, 1997), as used in section 3.3.

The paper propagates the uncertainty of the sensor pose ``q_j`` (and of the cell position
``x_i`` within its extent) through the pinhole projection ``f`` of eq. (14) with the UT to a
Gaussian on the pixel position ``m_{j,i}``, which then weights eq. (15).

Sigma points of an ``n``-dimensional ``N(mu, P)`` are ``mu`` and ``mu +- sqrt(n + kappa) S_k``
for the columns ``S_k`` of a square root of ``P``; their weights are ``kappa / (n + kappa)`` and
``1 / (2 (n + kappa))``. The default ``kappa = 3 - n`` matches the fourth moment of a Gaussian,
Julier and Uhlmann's choice.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fusion._validation import covariance, finite_array
from fusion.errors import FusionInputError


def psd_sqrt(cov: np.ndarray) -> np.ndarray:
    """A square root ``S`` with ``S S^T = cov`` of a PSD matrix, via the eigendecomposition.

    Unlike Cholesky it accepts singular covariances (a noise-free component).
    """
    w, v = np.linalg.eigh(cov)
    return v * np.sqrt(np.clip(w, 0.0, None))


def sigma_points(
    mean: np.ndarray, cov: np.ndarray, kappa: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Sigma points and weights of ``N(mean, cov)``.

    Args:
        mean: (n,) mean.
        cov: (n, n) symmetric PSD covariance.
        kappa: spread parameter; None means ``3 - n``. ``n + kappa`` must be > 0.

    Returns:
        ``(points, weights)``: (2n+1, n) sigma points and (2n+1,) weights summing to 1.
    """
    mean = finite_array("ut.mean", mean, (None,))
    n = mean.shape[0]
    cov = covariance("ut.cov", cov, n)
    k = 3.0 - n if kappa is None else float(kappa)
    if n + k <= 0.0:
        raise FusionInputError(f"ut.kappa: n + kappa = {n + k} must be > 0")
    s = psd_sqrt(cov) * np.sqrt(n + k)
    points = np.concatenate([mean[None], mean + s.T, mean - s.T])
    weights = np.full(2 * n + 1, 0.5 / (n + k))
    weights[0] = k / (n + k)
    return points, weights


def unscented_transform(
    f: Callable[[np.ndarray], np.ndarray],
    mean: np.ndarray,
    cov: np.ndarray,
    kappa: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Mean and covariance of ``f(x)`` for ``x ~ N(mean, cov)`` by the UT.

    Args:
        f: maps (2n+1, n) points to (2n+1, m) outputs (vectorised over the first axis).
        mean: (n,) input mean.
        cov: (n, n) input covariance.
        kappa: see :func:`sigma_points`.

    Returns:
        ``(mean_y, cov_y)``: (m,) and (m, m).
    """
    pts, w = sigma_points(mean, cov, kappa)
    y = np.asarray(f(pts), dtype=np.float64)
    mu = w @ y
    d = y - mu
    return mu, (w[:, None] * d).T @ d
