"""Expected value of a binary image under 2D Gaussians on the pixel position: eq. (15)'s sum.

Eq. (15) sums ``p(s | m) p(m)`` over pixels ``m``; with a binary image ``s`` it reduces to the
Gaussian-weighted *fire fraction* ``f = sum_m s(m) p(m)``, the probability that the cell's pixel
is segmented as fire. This module computes ``f`` for many Gaussians ``N(mu_i, Sigma_i)`` at once.

Method (exact up to the stated approximations, no per-cell pixel loops):

1. Cells whose 4-sigma box contains no fire pixel have ``f = 0``; cells whose box is all fire
   have ``f = 1`` (an integral image answers both in O(1) per cell; the neglected Gaussian tail
   beyond 4 sigma is < 7e-5).
2. For the rest, a Gaussian scale space of the image is built: level ``k >= 1`` is the image
   blurred with variance ``V_k = (4/3) 4^(k-1)`` px^2 and sampled every ``h_k = 2^(k-1)`` px
   (so the blur spans ~1.15 samples, which keeps bilinear interpolation accurate); level 0 is
   the image itself. Because Gaussians compose, ``N(mu, Sigma) * s = N(mu, Sigma - V I) * (G_V * s)``
   for any ``V`` not above the smallest eigenvalue of ``Sigma``: each cell reads the coarsest
   level whose effective blur fits, and integrates the remaining (residual) Gaussian by a
   Gauss-Hermite product rule aligned with its principal axes, 5 nodes across and 5 to 25 along
   (enough that nodes are never more than ~2.4 blur widths apart).
3. Pixels beyond the image border are the mirror image of those inside (OpenCV's
   ``BORDER_REFLECT``); the Monte-Carlo reference reflects its samples the same way.

The effective blur of level k is ``V_k - 1/12 + h_k^2/6``: the discrete blur of a
piecewise-constant image, and the average smoothing added by bilinear interpolation.
"""

from __future__ import annotations

import cv2
import numpy as np

_TAIL_SIGMA = 4.0
_N_MINOR = 5
_N_MAJOR_CHOICES = (5, 7, 9, 11, 13, 17, 21, 25)
_MAX_NODE_GAP_BLURS = 2.4  # largest residual node spacing, in units of the level's blur
_MAX_LEVEL = 8
_REMAP_COLS = 4096  # cv2.remap needs maps narrower than SHRT_MAX


def reflect_into(x: np.ndarray, size: int) -> np.ndarray:
    """Mirror pixel coordinates into ``[-0.5, size - 0.5]`` (OpenCV's ``BORDER_REFLECT``)."""
    # One reflection at each border is exact for overshoots up to the image size, which covers
    # every Gaussian node of a cell whose mean lies on the image.
    y = np.abs(np.asarray(x, dtype=np.float64) + 0.5)
    return size - np.abs(size - y) - 0.5


def _level_variance(k: int) -> float:
    return 0.0 if k == 0 else (4.0 / 3.0) * 4.0 ** (k - 1)


def _level_step(k: int) -> int:
    return 1 if k == 0 else 2 ** (k - 1)


def level_effective_variance(k: int) -> float:
    """Effective blur variance (px^2) of scale-space level ``k`` (module docstring)."""
    h = _level_step(k)
    return _level_variance(k) - 1.0 / 12.0 + h * h / 6.0


def _gh(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.hermite_e.hermegauss(n)
    return x, w / w.sum()


_GH = {n: _gh(n) for n in (_N_MINOR, *_N_MAJOR_CHOICES)}
_GH_GAP = {n: float(np.min(np.diff(_GH[n][0]))) for n in _N_MAJOR_CHOICES}


class GaussianImageExpectation:
    """Computes ``E[s(m)]`` for ``m ~ N(mu, Sigma)`` over one binary image (module docstring).

    Args:
        image: (H, W) binary image (bool or uint8, nonzero = fire).
    """

    def __init__(self, image: np.ndarray) -> None:
        """Prepare the integral image; scale-space levels are built on demand."""
        self.u8 = (np.asarray(image) != 0).astype(np.uint8)
        self.height, self.width = self.u8.shape
        self.any_fire = bool(self.u8.any())
        self.integral = cv2.integral(self.u8, sdepth=cv2.CV_32S) if self.any_fire else None
        self._levels: dict[int, tuple[np.ndarray, int, int]] = {}
        self._crop: tuple[int, int, int, int] | None = None

    # -- step 1 ------------------------------------------------------------------------------
    def _box_fraction(self, mean: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fire pixel count and pixel count of boxes ``mean +- half`` clipped to the image."""
        x0 = np.clip(np.floor(mean[:, 0] - half[:, 0] + 0.5), 0, self.width).astype(np.intp)
        x1 = np.clip(np.floor(mean[:, 0] + half[:, 0] + 0.5) + 1, 0, self.width).astype(np.intp)
        y0 = np.clip(np.floor(mean[:, 1] - half[:, 1] + 0.5), 0, self.height).astype(np.intp)
        y1 = np.clip(np.floor(mean[:, 1] + half[:, 1] + 0.5) + 1, 0, self.height).astype(np.intp)
        ii = self.integral
        fire = ii[y1, x1] - ii[y0, x1] - ii[y1, x0] + ii[y0, x0]
        return fire, (x1 - x0) * (y1 - y0)

    # -- step 2 ------------------------------------------------------------------------------
    def _level(self, k: int) -> tuple[np.ndarray, int, int]:
        """Level ``k`` over the crop: (array, x offset, y offset) in original pixels."""
        if k in self._levels:
            return self._levels[k]
        if k == 0:
            x0, y0, x1, y1 = self._crop  # type: ignore[misc]
            lvl = (self.u8[y0:y1, x0:x1].astype(np.float32), x0, y0)
        else:
            prev, ox, oy = self._level(k - 1)
            if k == 1:
                out = cv2.GaussianBlur(
                    prev, (0, 0), np.sqrt(_level_variance(1)), borderType=cv2.BORDER_REFLECT
                )
            else:  # add variance 3 V_{k-1} = 4 h_{k-1}^2, i.e. sigma 2 samples, then decimate
                out = cv2.GaussianBlur(prev, (0, 0), 2.0, borderType=cv2.BORDER_REFLECT)[::2, ::2]
            lvl = (np.ascontiguousarray(out), ox, oy)
        self._levels[k] = lvl
        return lvl

    def _sample(self, k: int, xy: np.ndarray) -> np.ndarray:
        """Bilinear samples of level ``k`` at original-pixel points (M, 2) -> (M,)."""
        arr, ox, oy = self._level(k)
        h = _level_step(k)
        m = xy.shape[0]
        cols = min(m, _REMAP_COLS)
        rows = -(-m // cols)
        pad = rows * cols - m
        x = reflect_into(xy[:, 0], self.width)
        y = reflect_into(xy[:, 1], self.height)
        mx = np.pad((x - ox) / h, (0, pad)).astype(np.float32).reshape(rows, cols)
        my = np.pad((y - oy) / h, (0, pad)).astype(np.float32).reshape(rows, cols)
        # Beyond the crop the image holds no fire; its edge values are ~0 by the crop margin.
        out = cv2.remap(arr, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return out.ravel()[:m]

    def expect(self, mean: np.ndarray, cov: np.ndarray) -> np.ndarray:
        """Fire fraction ``f`` for Gaussians on the pixel position.

        Args:
            mean: (N, 2) pixel means ``(u, v)``, pixel centres at integer coordinates.
            cov: (N, 2, 2) pixel covariances, px^2 (symmetric, PSD).

        Returns:
            (N,) float64 values in [0, 1].
        """
        n = mean.shape[0]
        f = np.zeros(n)
        if not self.any_fire or n == 0:
            return f
        a, b, c = cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 1]
        half = _TAIL_SIGMA * np.sqrt(np.stack([a, c], axis=1)) + 0.5
        fire, area = self._box_fraction(mean, half)
        full = (fire == area) & (area > 0)
        f[full] = 1.0
        mixed = np.flatnonzero((fire > 0) & ~full)
        if mixed.size == 0:
            return f
        mean_m, a, b, c, half = mean[mixed], a[mixed], b[mixed], c[mixed], half[mixed]
        # principal axes of each 2x2 covariance (closed form)
        tr, det_half = 0.5 * (a + c), np.sqrt(np.maximum(0.25 * (a - c) ** 2 + b * b, 0.0))
        lam1, lam2 = tr + det_half, np.maximum(tr - det_half, 0.0)
        ang = 0.5 * np.arctan2(2.0 * b, a - c)
        e1 = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        e2 = np.stack([-e1[:, 1], e1[:, 0]], axis=1)
        veff = np.array([level_effective_variance(k) for k in range(_MAX_LEVEL + 1)])
        level = np.clip(np.searchsorted(veff, lam2, side="right") - 1, 0, _MAX_LEVEL)
        self._set_crop(mean_m, half, int(level.max()))
        v_l = veff[level]
        s1 = np.sqrt(np.maximum(lam1 - v_l, 0.0))
        s2 = np.sqrt(np.maximum(lam2 - v_l, 0.0))
        blur = np.sqrt(v_l)
        ratio = s1 / np.maximum(blur, 1e-9)
        n_major = np.full(mixed.size, _N_MAJOR_CHOICES[-1])
        for nm in reversed(_N_MAJOR_CHOICES):
            n_major[ratio * _GH_GAP[nm] <= _MAX_NODE_GAP_BLURS] = nm
        xm, wm = _GH[_N_MINOR]
        for k in np.unique(level):
            for nm in np.unique(n_major[level == k]):
                sel = np.flatnonzero((level == k) & (n_major == nm))
                x1, w1 = _GH[int(nm)]
                # nodes: mean + x1 * s1 * e1 + x2 * s2 * e2, weights w1 * w2
                off1 = x1[None, :, None] * (s1[sel, None, None] * e1[sel, None, :])
                off2 = xm[None, :, None] * (s2[sel, None, None] * e2[sel, None, :])
                pts = mean_m[sel, None, None, :] + off1[:, :, None, :] + off2[:, None, :, :]
                vals = self._sample(int(k), pts.reshape(-1, 2)).reshape(sel.size, nm, _N_MINOR)
                f[mixed[sel]] = (vals @ wm) @ w1
        return np.clip(f, 0.0, 1.0)

    def _set_crop(self, mean: np.ndarray, half: np.ndarray, max_level: int) -> None:
        """Choose the region over which levels are built: the fire pixels plus a margin."""
        if self._crop is not None:
            return
        ys, xs = np.nonzero(self.u8)
        margin = int(np.ceil(_TAIL_SIGMA * np.sqrt(_level_variance(max_level + 1)))) + 4
        margin = max(margin, 2 ** (max_level + 1))
        x0 = max(int(xs.min()) - margin, 0)
        x1 = min(int(xs.max()) + margin + 1, self.width)
        y0 = max(int(ys.min()) - margin, 0)
        y1 = min(int(ys.max()) + margin + 1, self.height)
        self._crop = (x0, y0, x1, y1)
