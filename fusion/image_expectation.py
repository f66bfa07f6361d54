"""Expected value of a binary image under 2D Gaussians on the pixel position: eq. (15)'s sum.

Eq. (15) sums ``p(s | m) p(m)`` over pixels ``m``; with a binary image ``s`` it reduces to the
Gaussian-weighted *fire fraction* ``f = sum_m s(m) p(m)``, the probability that the cell's pixel
is segmented as fire. This module computes ``f`` for many Gaussians ``N(mu_i, Sigma_i)`` at once.

Method (no per-cell pixel loops):

1. Cells whose 4-sigma box contains no fire pixel have ``f = 0``; cells whose box is all fire
   have ``f = 1`` (an integral image answers both in O(1) per cell; the neglected Gaussian tail
   beyond 4 sigma is < 7e-5).
2. For the rest, a Gaussian scale space of the image is used. Level 0 is the image itself;
   level ``k >= 1`` is the image blurred with the discrete variance ``V_k = 2^((k-1)/2)`` px^2
   (four levels per factor 4: neighbouring levels differ by a factor ~sqrt(2)). Because
   Gaussians compose, ``N(mu, Sigma) * s = N(mu, Sigma - V I) * (G_V * s)`` for any ``V`` not
   above the smallest eigenvalue of ``Sigma``: each cell reads the coarsest level whose
   effective blur fits and integrates the remaining (residual) Gaussian by a product rule
   aligned with its principal axes, bilinear samples of the level at the rule's nodes.
3. Pixels beyond the image border are the mirror image of those inside (OpenCV's
   ``BORDER_REFLECT``): levels are built from the mirrored image, so nodes a little beyond the
   border (up to 3 blur widths) read its mirror image directly; nodes further out are reflected
   into the image, once per border as :func:`reflect_into` (exact for overshoots up to the
   image size). The Monte-Carlo reference reflects its samples the same way.

Levels. A level is stored on a grid of step ``h_k``, the largest power of two with
``V_k >= 9 h_k^2`` (three samples per blur width, which keeps bilinear interpolation accurate),
and, when its blur allows (``V_k - h_k^2 >= 2.25 (2 h_k)^2``), computed at step ``2 h_k``:
``cv2.pyrDown`` halvings (binomial blurs of variance one sample^2 each), separable Gaussian
blurs, then ``cv2.pyrUp`` (one output sample^2 of variance at both output phases). Within an
octave (a compute step) the blurs are chained from level to level. The blur kernels are
sampled Gaussians whose discrete variance is solved to the exact increment, so ``V_k`` is exact.
A level is built over the image plus the overshoot read without reflection, intersected with
the fire's reach: elsewhere it is exactly zero, its kernels having finite support. The region
depends on the image only, and the arrays lie on a fixed grid per octave, so the values a cell
reads (and its node coordinates, hence ``cv2.remap``'s quantised weights) do not depend on the
other cells: a cell's ``f`` is bit-for-bit the same whichever cells it is computed with. The
levels can be built ahead, in a background thread (:meth:`GaussianImageExpectation.prefetch`):
OpenCV releases the GIL.

Residual rule and its error bound. Along each principal axis, with ``rho`` the residual
standard deviation in units of the level's blur width, the rule is Gauss-Hermite with the
fewest nodes (1 to 8) whose worst-case error is at most 3e-3, or, beyond ``rho = 1.48``, equally
spaced nodes 1.25 blur widths apart over +-4 residual sigmas with Gaussian weights (at most 47
nodes along the major axis, 15 along the minor one). Most cells are handled in bulk with the
rules 4 x 3 or 5 x 3 nodes (the level ladder keeps the minor ``rho`` below 0.66, so 3 minor
nodes suffice above level 0), each used only where it meets the tolerance. Bound: for any
image with values in [0, 1], the 1D rule's error is at most
``0.5 * || N(0, V + s^2) - sum_i w_i N(s x_i, V) ||_1``, tabulated numerically: <= 3e-3 for the
Gauss-Hermite choices; for the uniform rule <= 3e-4 along the major axis up to ``rho = 8.5``
(1.1e-3 at 9, 3.3e-3 at 10: more only for residual ellipses over ten blur widths long) and
along the minor one up to ``rho = 2.5`` (1.6e-3 at 3, 6.8e-3 at 3.5: reached only on level 0,
by standard deviations below ~1 px). The product rule's error is at most the sum of its axes'
errors, so <= 6e-3; against exact pixel sums the total error measured on the benchmark scene
is 1.2e-3 at most (1.7e-4 RMS).

Other approximations. The effective blur of level k is ``V_k - 1/12 + h_k^2/6``: the discrete
blur of a piecewise-constant image, and the average smoothing added by bilinear interpolation.
Its position-dependent part (a variance between 0 and ``h_k^2 / 4``) and ``cv2.remap``'s
1/32-sample coordinate quantisation stay near 1e-3 in ``f`` at worst where ``h_k^2 <= V_k / 9``,
i.e. from ~3 px of standard deviation up (measured: 1e-3 maximum against exact pixel sums).
Below, the levels are stored at the pixel step and the error grows as the blur shrinks: up to
~1e-2 for standard deviations of 1 to 3 px, and below ~0.5 px the bilinear reading of level 0
is only a coarse model of the pixel squares (errors up to ~0.1 on pixel-level noise), as in the
earlier implementation. The arithmetic is float32 (relative error ~1e-6).
"""

from __future__ import annotations

import itertools
import os
import threading
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np

_TAIL_SIGMA = 4.0
_LEVELS_PER_OCTAVE = 4  # levels per factor 4 of variance
_STORE_Q2 = 9.0  # a level is stored with step h only if V >= 9 h^2
_COMPUTE_Q2 = 2.25  # ... and computed at step 2h (then pyrUp) only if V - h^2 >= 2.25 (2h)^2
_MAX_LEVEL = 40  # V up to 2^19.5 px^2
# Largest rho (residual sigma / level blur) for which Gauss-Hermite with n = 1..8 nodes has a
# worst-case 1D error <= 3e-3 (module docstring).
_GH_RHO_MAX = (0.1117, 0.4161, 0.6712, 0.8784, 1.0542, 1.2089, 1.3481, 1.4757)
_GH_MAX = len(_GH_RHO_MAX)
_UNIFORM_SPACING = 1.25  # blur widths between nodes of the uniform rule
_UNIFORM_EXTENT = 4.0  # residual sigmas covered by the uniform rule
_UNIFORM_MAX_HALF = (23, 7)  # at most 47 nodes along the major axis, 15 along the minor one
_FREE_OVERSHOOT = 3.0  # level blur widths beyond the image read without reflecting nodes
_CHUNK = 32000  # cells per cv2.remap call (maps must be narrower than SHRT_MAX)


def reflect_into(x: np.ndarray, size: int) -> np.ndarray:
    """Mirror pixel coordinates into ``[-0.5, size - 0.5]`` (OpenCV's ``BORDER_REFLECT``)."""
    # One reflection at each border is exact for overshoots up to the image size, which covers
    # every Gaussian node of a cell whose mean lies on the image.
    y = np.abs(np.asarray(x, dtype=np.float64) + 0.5)
    return size - np.abs(size - y) - 0.5


def _gaussian_kernel(variance: float) -> tuple[np.ndarray, int]:
    """Sampled Gaussian, truncated near 4 sigma and normalised, with this discrete variance."""
    r = max(int(np.ceil(4.0 * np.sqrt(variance))), 1)
    x = np.arange(-r, r + 1, dtype=np.float64)

    def build(sigma: float) -> tuple[np.ndarray, float]:
        k = np.exp(-0.5 * (x / sigma) ** 2)
        k /= k.sum()
        return k, float(k @ (x * x))

    lo, hi = 1e-3, np.sqrt(variance) + 1.0
    for _ in range(60):  # with the support fixed, the variance grows monotonically with sigma
        mid = 0.5 * (lo + hi)
        if build(mid)[1] < variance:
            lo = mid
        else:
            hi = mid
    k, _ = build(0.5 * (lo + hi))
    return k.astype(np.float32).reshape(-1, 1), r


class _Level:
    """Construction of scale-space level ``k`` (module docstring, "Levels").

    Within an octave (levels sharing a compute step) the blurs are chained: level ``k`` is
    blurred from the previous level of its octave before that one's pyrUp, the first level
    from the octave's base (the mirrored image halved ``octave`` times).
    """

    def __init__(self, k: int, prev: _Level | None) -> None:
        if k == 0:
            v, h, hc = 0.0, 1, 1
        else:
            v = 2.0 ** ((k - 1) / (_LEVELS_PER_OCTAVE / 2.0))
            h = 1
            while v >= _STORE_Q2 * (2 * h) ** 2 * (1.0 - 1e-9):
                h *= 2
            hc = 2 * h if v - h * h >= _COMPUTE_Q2 * (2 * h) ** 2 * (1.0 - 1e-9) else h
        self.variance = v  # discrete blur variance, px^2
        self.step = h  # storage step, px
        self.compute_step = hc  # step of the blur, px
        self.octave = hc.bit_length() - 1  # pyrDown halvings before the blur
        up = float(h * h) if hc > h else 0.0  # variance of the final pyrUp, px^2
        self.pre_variance = v - up  # before the pyrUp
        chained = prev is not None and prev.octave == self.octave
        self.parent = k - 1 if chained else None
        start = prev.pre_variance if chained else (hc * hc - 1) / 3.0  # pyrDown halvings
        blur = (self.pre_variance - start) / (hc * hc)  # in compute samples^2
        self.kernel, radius = _gaussian_kernel(blur) if blur > 1e-12 else (None, 0)
        self.reach = radius + (prev.reach if chained else 0)  # blur taps, compute samples
        # reach of the construction, px: pyrDown taps, blur taps, pyrUp taps
        self.support = 2 * (hc - 1) + self.reach * hc + (hc if hc > h else 0)
        self.effective = v - 1.0 / 12.0 + h * h / 6.0


def _ladder() -> list[_Level]:
    levels: list[_Level] = []
    for k in range(_MAX_LEVEL + 1):
        levels.append(_Level(k, levels[-1] if levels else None))
    return levels


_LEVELS = _ladder()
_VEFF = np.array([lv.effective for lv in _LEVELS])
# overshoot beyond the image (px) that level k reads without reflecting the nodes
_FREE = np.array(
    [np.ceil(_FREE_OVERSHOOT * np.sqrt(_VEFF[min(k + 1, _MAX_LEVEL)])) for k in range(len(_VEFF))]
)
# Canonical grid of each octave: sample j of a level of octave o and step h lies at
# x = -pad_o + j h whatever region is built, so that node coordinates, hence cv2.remap's
# quantised weights, depend on nothing but the cell and the image.
_OCTAVE_PAD: dict[int, int] = {}
for _k, _lv in enumerate(_LEVELS):
    _need = int(_FREE[_k]) + 2 * _lv.step + 2 + _lv.support + 2 * _lv.compute_step
    _hc = _lv.compute_step
    _OCTAVE_PAD[_lv.octave] = max(_OCTAVE_PAD.get(_lv.octave, 0), _hc * -(-_need // _hc))
_VEFF32 = _VEFF.astype(np.float32)
_INV_BLUR32 = (1.0 / np.sqrt(_VEFF)).astype(np.float32)
_FREE32 = _FREE.astype(np.float32)


def _level_below(variance: float) -> int:
    """The coarsest level whose effective variance is at most ``variance`` (level 0 at least)."""
    k = int(np.searchsorted(_VEFF32, np.float32(variance), side="right")) - 1
    return min(max(k, 0), _MAX_LEVEL)


def level_effective_variance(k: int) -> float:
    """Effective blur variance (px^2) of scale-space level ``k`` (module docstring)."""
    return float(_VEFF[k])


def _gh(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.hermite_e.hermegauss(n)
    return x.astype(np.float32)[:, None], (w / w.sum()).astype(np.float32)


_GH = {n: _gh(n) for n in range(1, _GH_MAX + 1)}
# the rules of most cells, (major, minor) Gauss-Hermite nodes: the first wherever it meets the
# tolerance, the second for larger major residuals (above level 0 the minor residual is below
# 0.66 blur widths, within the 3-node rule's range)
_STD_RULES = ((4, 3), (5, 3))
_STD_RHO = tuple(
    (np.float32(_GH_RHO_MAX[n1 - 1]), np.float32(_GH_RHO_MAX[n2 - 1])) for n1, n2 in _STD_RULES
)
# reach of the nodes (residual sigmas) of the standard rules' axes, the larger of the two
_STD_REACH = tuple(
    np.float32(max(_GH[r[ax]][0].max() for r in _STD_RULES) * (1 + 1e-6)) for ax in range(2)
)
_RULE_REACH = np.array(
    [0.0]
    + [float(_GH[n][0].max()) * (1 + 1e-6) for n in range(1, _GH_MAX + 1)]
    + [_UNIFORM_EXTENT * (1 + 1e-6)],
    dtype=np.float32,
)
_GH_WEIGHTS = {
    (n1, n2): np.outer(_GH[n1][1], _GH[n2][1]).reshape(-1, 1)
    for n1 in range(1, _GH_MAX + 1)
    for n2 in range(1, _GH_MAX + 1)
}


def _rule_codes(rho: np.ndarray, max_half: int) -> np.ndarray:
    """Per-axis rule: Gauss-Hermite with ``code`` nodes (<= 8), or uniform, ``8 + half``."""
    code = np.ones(rho.shape, dtype=np.int64)
    hi = float(rho.max())
    for t in _GH_RHO_MAX:
        if hi <= t:
            break
        code += rho > t
    big = np.flatnonzero(code > _GH_MAX)
    if big.size:
        half = np.floor(_UNIFORM_EXTENT * rho[big] / _UNIFORM_SPACING)
        code[big] = _GH_MAX + np.minimum(half, max_half).astype(np.int64)
    return code


def _rule_reach(code: np.ndarray) -> np.ndarray:
    """Largest |node| of each rule (residual sigmas), float32."""
    return _RULE_REACH.take(np.minimum(code, _GH_MAX + 1))


def _rule(code: int, rho: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nodes (n, 1) or (n, C) in residual sigmas, and weights (n,) or (n, C), float32.

    ``rho`` (with the cells ``idx`` of the batch) matters only to the uniform rules.
    """
    if code <= _GH_MAX:
        return _GH[code]
    half = code - _GH_MAX
    step = np.minimum(_UNIFORM_SPACING / rho.take(idx).astype(np.float64), _UNIFORM_EXTENT / half)
    x = np.arange(-half, half + 1, dtype=np.float64)[:, None] * step[None, :]
    w = np.exp(-0.5 * x * x)
    w /= w.sum(axis=0, keepdims=True)
    return x.astype(np.float32), w.astype(np.float32)


def _weights(c1: int, w1: np.ndarray, c2: int, w2: np.ndarray) -> np.ndarray:
    """Product-rule weights, (n1 * n2, 1) or (n1 * n2, C)."""
    if c1 <= _GH_MAX and c2 <= _GH_MAX:
        return _GH_WEIGHTS[c1, c2]
    wa = w1[:, None, None] if w1.ndim == 1 else w1[:, None, :]
    wb = w2[None, :, None] if w2.ndim == 1 else w2[None, :, :]
    prod = wa * wb
    return prod.reshape(w1.shape[0] * w2.shape[0], prod.shape[-1])


def _nodes(
    mu: np.ndarray,
    major: np.ndarray,
    minor: np.ndarray,
    x1: np.ndarray,
    x2: np.ndarray,
    mirror: tuple[float, float] | None,
) -> np.ndarray:
    """One coordinate of the product-rule nodes, (n1 * n2, C) float32 on the level's array."""
    outer = x1 * major
    outer += mu  # (n1, C)
    inner = x2 * minor  # (n2, C)
    pts = (outer[:, None, :] + inner[None, :, :]).reshape(-1, mu.shape[0])
    if mirror is not None:
        lo, hi = np.float32(mirror[0]), np.float32(mirror[1])
        pts = np.where(pts < lo, 2 * lo - pts, pts)
        pts = np.where(pts > hi, 2 * hi - pts, pts)
    return pts


_POOL: dict[int, ThreadPoolExecutor | None] = {}  # by process (threads do not survive a fork)
_POOL_LOCK = threading.Lock()
_WORKER = threading.local()


def _mark_worker() -> None:
    _WORKER.active = True


def background() -> ThreadPoolExecutor | None:
    """A one-thread pool for work that overlaps the caller's, or None.

    OpenCV releases the GIL, so its calls there run concurrently with numpy code here. None on
    a single CPU, and inside the pool's own thread (where waiting for it would deadlock).
    """
    if getattr(_WORKER, "active", False):
        return None
    pid = os.getpid()
    with _POOL_LOCK:
        if pid not in _POOL:
            _POOL.clear()
            cpus = os.cpu_count() or 1
            _POOL[pid] = (
                ThreadPoolExecutor(1, thread_name_prefix="fusion", initializer=_mark_worker)
                if cpus > 1
                else None
            )
        return _POOL[pid]


def _reflect_index(start: int, stop: int, size: int) -> np.ndarray:
    """Pixel indices ``start..stop-1`` mirrored into ``[0, size)`` (BORDER_REFLECT)."""
    i = np.mod(np.arange(start, stop), 2 * size)
    return np.where(i >= size, 2 * size - 1 - i, i)


class GaussianImageExpectation:
    """Computes ``E[s(m)]`` for ``m ~ N(mu, Sigma)`` over one binary image (module docstring).

    Args:
        image: (H, W) binary image (bool or uint8, nonzero = fire).
    """

    def __init__(self, image: np.ndarray) -> None:
        """Keep a 0/1 view of the image; the integral image and levels are built on demand."""
        img = np.asarray(image)
        self.u8 = img.view(np.uint8) if img.dtype == np.bool_ else (img != 0).view(np.uint8)
        self.height, self.width = self.u8.shape
        self.any_fire = bool(self.u8.any())
        self._integral: np.ndarray | None = None
        self._fire_box: tuple[int, int, int, int] | None = None
        self._levels: dict[int, tuple[np.ndarray, int, int]] = {}
        self._bases: dict[int, tuple[np.ndarray, int, int, int]] = {}
        self._chains: dict[int, np.ndarray] = {}
        self._regions: dict[int, tuple[int, int, int, int]] = {}

    def expect(self, mean: np.ndarray, cov: np.ndarray) -> np.ndarray:
        """Fire fraction ``f`` for Gaussians on the pixel position.

        Args:
            mean: (N, 2) pixel means ``(u, v)``, pixel centres at integer coordinates.
            cov: (N, 2, 2) pixel covariances, px^2 (symmetric, PSD).

        Returns:
            (N,) float64 values in [0, 1].
        """
        mean = np.asarray(mean, dtype=np.float64)
        cov = np.asarray(cov, dtype=np.float64)
        return self.expect_moments(mean[:, 0], mean[:, 1], cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 1])

    def expect_moments(
        self, mu_u: np.ndarray, mu_v: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
    ) -> np.ndarray:
        """:meth:`expect` with flat (N,) moments: means, covariance ``[[a, b], [b, c]]``."""
        n = mu_u.shape[0]
        if not self.any_fire or n == 0:
            return np.zeros(n)
        mu_u, mu_v, a, b, c = (np.asarray(x, dtype=np.float32) for x in (mu_u, mu_v, a, b, c))
        fire, other = self._box_counts(mu_u, mu_v, a, c)
        has_fire = fire > 0
        f = (has_fire & (other == 0)).astype(np.float64)
        has_fire &= other > 0
        mixed = np.flatnonzero(has_fire)
        if mixed.size:
            f[mixed] = self._mixed(
                mu_u.take(mixed), mu_v.take(mixed), a.take(mixed), b.take(mixed), c.take(mixed)
            )
        return f

    def prefetch(self, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> None:
        """Build the integral image and the levels that covariances like these will read.

        Optional (everything is built on demand); meant to run in a background thread while
        the covariances of all cells are still being computed from a sample of them. Nothing
        else may use this object until it returns.

        Args:
            a: (M,) covariance entries ``[[a, b], [b, c]]`` (px^2) of some of the cells (NaN
                for cells to ignore).
            b: see ``a``.
            c: see ``a``.
        """
        if not self.any_fire or a.size == 0:
            return
        self._integral_image()
        a, b, c = (np.asarray(x, dtype=np.float32) for x in (a, b, c))
        lam2 = 0.5 * (a + c) - np.sqrt(0.25 * (a - c) ** 2 + b * b)
        lam2 = lam2[np.isfinite(lam2)]  # NaN: cells that will not be evaluated
        if lam2.size == 0:
            return
        k_lo, k_hi = (_level_below(float(x)) for x in (lam2.min(), lam2.max()))
        tops: dict[int, int] = {}
        for k in range(k_lo, k_hi + 1):
            tops[_LEVELS[k].octave] = k
        for octave, top in tops.items():
            self._octave_base(octave, top)
        for k in range(k_lo, k_hi + 1):
            self._level(k)

    # -- step 1 ------------------------------------------------------------------------------
    def _box_counts(
        self, mu_u: np.ndarray, mu_v: np.ndarray, a: np.ndarray, c: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Fire and background pixel counts of the cells' 4-sigma boxes.

        The box spans the pixels whose squares meet ``mean +- 4 sigma``, clipped to the image.
        """
        w, h = self.width, self.height
        n = mu_u.shape[0]
        bounds = np.empty((4, n), dtype=np.float32)  # first and last + 1 column, same for rows
        half = np.sqrt(a)
        half *= np.float32(_TAIL_SIGMA)
        np.subtract(mu_u, half, out=bounds[0])
        half += np.float32(2.0)
        np.add(mu_u, half, out=bounds[1])
        np.sqrt(c, out=half)
        half *= np.float32(_TAIL_SIGMA)
        np.subtract(mu_v, half, out=bounds[2])
        half += np.float32(2.0)
        np.add(mu_v, half, out=bounds[3])
        np.clip(bounds[:2], 0.0, w, out=bounds[:2])
        np.clip(bounds[2:], 0.0, h, out=bounds[2:])
        np.floor(bounds, out=bounds)
        area = bounds[1] - bounds[0]
        area *= bounds[3] - bounds[2]
        integral = self._integral_image()
        if integral.dtype == np.float32:  # exact: the counts are integers below 2^24
            # the four corners (x0, y0), (x1, y0), (x0, y1), (x1, y1) by nearest-pixel reads
            corners = np.empty((4, n), dtype=np.float32)
            for st in range(0, n, _CHUNK):
                sl = slice(st, min(st + _CHUNK, n))
                mx = bounds[[0, 1, 0, 1], sl]
                my = bounds[[2, 2, 3, 3], sl]
                corners[:, sl] = cv2.remap(integral, mx, my, cv2.INTER_NEAREST)
        else:
            idx = bounds.astype(np.intp)
            flat = idx[[2, 2, 3, 3]] * (w + 1) + idx[[0, 1, 0, 1]]
            corners = integral.ravel().take(flat)
        fire = corners[3] - corners[1]
        fire -= corners[2]
        fire += corners[0]
        area -= fire
        return fire, area

    def _integral_image(self) -> np.ndarray:
        """(H + 1, W + 1) fire counts, float32 when exact (fewer than 2^24 pixels)."""
        if self._integral is None:
            exact32 = (self.width + 1) * (self.height + 1) < 2**24
            depth = cv2.CV_32F if exact32 else cv2.CV_32S
            self._integral = cv2.integral(self.u8, sdepth=depth)
        return self._integral

    # -- step 2 ------------------------------------------------------------------------------
    def _mixed(
        self, mu_u: np.ndarray, mu_v: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
    ) -> np.ndarray:
        """Step 2 for cells whose box holds both fire and background (float32 inputs)."""
        w, h = self.width, self.height
        half = np.float32(0.5)
        # principal axes of each 2x2 covariance (closed form, no trigonometry)
        hd = a - c
        hd *= half
        rad = np.sqrt(hd * hd + b * b)
        tr = a + c
        tr *= half
        lam1 = tr + rad
        lam2 = tr - rad
        flat = rad <= 0.0
        cos2 = hd / (rad + flat) + flat  # cosine of twice the major axis' angle
        cos2 *= half
        e1u = np.sqrt(np.abs(half + cos2))
        e1v = np.copysign(np.sqrt(np.abs(half - cos2)), b)
        # coarsest level whose effective blur fits, counted over the few levels in range
        k_lo, k_hi = _level_below(lam2.min()), _level_below(lam2.max())
        level = np.full(lam2.shape, k_lo, dtype=np.int64)
        for k in range(k_lo + 1, k_hi + 1):
            level += lam2 >= _VEFF32[k]
        v_l = _VEFF32.take(level)
        lam1 -= v_l
        lam2 -= v_l
        if lam2.min() < 0.0:  # below level 0's blur
            np.maximum(lam1, 0.0, out=lam1)
            np.maximum(lam2, 0.0, out=lam2)
        s1, s2 = np.sqrt(lam1), np.sqrt(lam2)
        inv_blur = _INV_BLUR32.take(level)
        rho1, rho2 = s1 * inv_blur, s2 * inv_blur
        # the standard rules cover most cells, the others go through the general path: rule 2
        # is the first standard rule, 1 the second (a larger major axis), 0 neither
        rule = (rho1 <= _STD_RHO[0][0]).view(np.int8) + (rho1 <= _STD_RHO[1][0])
        rule *= rho2 <= _STD_RHO[0][1]
        # cells whose nodes may reach beyond the level's free overshoot get reflected nodes
        reach = _STD_REACH[0] * s1
        reach += _STD_REACH[1] * s2
        reach -= _FREE32.take(level)
        mirror = (mu_u < reach) | (mu_v < reach)
        reach = -reach
        mirror |= (mu_u > reach + np.float32(w - 1)) | (mu_v > reach + np.float32(h - 1))
        rule *= ~mirror
        groups: list[tuple[int, int, int, bool, np.ndarray]] = []
        sel = (level << 2) | rule
        for k in range(k_lo, k_hi + 1):
            for r, (c1, c2) in zip((2, 1), _STD_RULES, strict=True):
                idx = np.flatnonzero(sel == ((k << 2) | r))
                if idx.size:
                    groups.append((k, c1, c2, False, idx))
        plain = rule > 0
        gen = np.flatnonzero(~plain)
        if gen.size:  # the other cells: rules per axis, grouped by (level, rules, mirror)
            c1 = _rule_codes(rho1.take(gen), _UNIFORM_MAX_HALF[0])
            c2 = _rule_codes(rho2.take(gen), _UNIFORM_MAX_HALF[1])
            # the reach of those rules along u and v, px
            r = _rule_reach(c1) * s1.take(gen) + _rule_reach(c2) * s2.take(gen)
            r -= _FREE32.take(level.take(gen))
            gu, gv = mu_u.take(gen), mu_v.take(gen)
            refl = (gu < r) | (gv < r) | (gu > np.float32(w - 1) - r) | (gv > np.float32(h - 1) - r)
            key = (level.take(gen) << 10) | (c1 << 5) | (c2 << 1) | refl
            order = np.argsort(key, kind="stable")
            key = key.take(order)
            cuts = [0, *(np.flatnonzero(key[1:] != key[:-1]) + 1).tolist(), key.size]
            for st, en in itertools.pairwise(cuts):
                kk = int(key[st])
                groups.append(
                    (kk >> 10, (kk >> 5) & 31, (kk >> 1) & 15, bool(kk & 1), gen.take(order[st:en]))
                )
        tops: dict[int, int] = {}
        for k, *_ in groups:
            tops[_LEVELS[k].octave] = max(tops.get(_LEVELS[k].octave, -1), k)
        for o, top in tops.items():
            self._octave_base(o, top)
        # per cell: mean and residual axes (scaled by their rules' nodes) on the level's array
        inv_t = np.ones(_MAX_LEVEL + 1, dtype=np.float32)
        off_t = np.zeros((2, _MAX_LEVEL + 1), dtype=np.float32)
        arrays = {}
        for k in {g[0] for g in groups}:
            arr, ix0, iy0 = self._level(k)
            lv = _LEVELS[k]
            pad = _OCTAVE_PAD[lv.octave]
            arrays[k] = (arr, ix0, iy0, pad, 1.0 / lv.step)
            inv_t[k] = 1.0 / lv.step
            off_t[:, k] = pad / lv.step - ix0, pad / lv.step - iy0
        inv = inv_t.take(level)
        mx = mu_u * inv
        mx += off_t[0].take(level)
        my = mu_v * inv
        my += off_t[1].take(level)
        s1 *= inv
        s2 *= inv
        ax, ay, bx, by = s1 * e1u, s1 * e1v, s2 * e1v, s2 * e1u
        np.negative(bx, out=bx)
        out = np.empty(lam1.size, dtype=np.float32)
        for k, c1, c2, refl, idx in groups:
            arr, ix0, iy0, pad, step_inv = arrays[k]
            mirror_x = mirror_y = None
            if refl:
                mirror_x = ((pad - 0.5) * step_inv - ix0, (w - 0.5 + pad) * step_inv - ix0)
                mirror_y = ((pad - 0.5) * step_inv - iy0, (h - 0.5 + pad) * step_inv - iy0)
            for st in range(0, idx.size, _CHUNK):
                ii = idx[st : st + _CHUNK]
                if ii.size == 1:  # numpy would sum a single column pairwise, not row by row
                    ii = np.repeat(ii, 2)
                x1, w1 = _rule(c1, rho1, ii)
                x2, w2 = _rule(c2, rho2, ii)
                px = _nodes(mx.take(ii), ax.take(ii), bx.take(ii), x1, x2, mirror_x)
                py = _nodes(my.take(ii), ay.take(ii), by.take(ii), x1, x2, mirror_y)
                vals = cv2.remap(arr, px, py, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
                # weighted sums row after row (never a single column): independent of the batch
                wgt = _weights(c1, w1, c2, w2)
                spec = "ij,i->j" if wgt.shape[1] == 1 else "ij,ij->j"
                out[ii] = np.einsum(spec, vals, wgt[:, 0] if wgt.shape[1] == 1 else wgt)
        res = out.astype(np.float64)
        return np.clip(res, 0.0, 1.0, out=res)

    def _level(self, k: int) -> tuple[np.ndarray, int, int]:
        """Level ``k`` over the region it is read from: (array, first column, first row).

        The region is the image plus the overshoot read without reflection, intersected with
        the fire's reach (beyond which the level is exactly zero: its kernels have finite
        support). It depends on the image only, so every cell reads the same values.
        """
        if k in self._levels:
            return self._levels[k]
        lv = _LEVELS[k]
        hc, step = lv.compute_step, lv.step
        arr = self._chain(k)
        _, bx0, by0 = self._octave_base(lv.octave, k)
        x0, x1, y0, y1 = self._region(k)  # px on the canonical grid
        if hc > step:  # pyrUp the region plus one compute sample
            c0, d0 = max(x0 // hc - 1, bx0), max(y0 // hc - 1, by0)
            c1 = min(-(-x1 // hc) + 1, bx0 + arr.shape[1])
            d1 = min(-(-y1 // hc) + 1, by0 + arr.shape[0])
            arr = cv2.pyrUp(arr[d0 - by0 : d1 - by0, c0 - bx0 : c1 - bx0])
            bx0, by0 = 2 * c0, 2 * d0
        i0, j0 = max(x0 // step, bx0), max(y0 // step, by0)
        i1 = min(-(-x1 // step), bx0 + arr.shape[1])
        j1 = min(-(-y1 // step), by0 + arr.shape[0])
        self._levels[k] = (arr[j0 - by0 : j1 - by0, i0 - bx0 : i1 - bx0], i0, j0)
        return self._levels[k]

    def _chain(self, k: int) -> np.ndarray:
        """Level ``k`` before its pyrUp, over its octave's base region."""
        if k not in self._chains:
            lv = _LEVELS[k]
            if lv.parent is None:
                src = self._octave_base(lv.octave, k)[0]
            else:
                src = self._chain(lv.parent)
            if lv.kernel is not None:
                src = cv2.sepFilter2D(
                    src, -1, lv.kernel, lv.kernel, borderType=cv2.BORDER_REPLICATE
                )
            self._chains[k] = src
        return self._chains[k]

    def _region(self, k: int) -> tuple[int, int, int, int]:
        """Where level ``k`` is read and not zero: ``[x0, x1) x [y0, y1)``, px, canonical grid."""
        if k in self._regions:
            return self._regions[k]
        lv = _LEVELS[k]
        pad = _OCTAVE_PAD[lv.octave]
        margin = int(_FREE[k]) + lv.step + 1  # overshoot read, plus bilinear neighbours
        if self._fire_box is None:
            self._fire_box = cv2.boundingRect(self.u8)
        fx, fy, fw, fh = self._fire_box
        out = []
        for lo, hi, size in ((fx, fx + fw - 1, self.width), (fy, fy + fh - 1, self.height)):
            if margin <= size:  # fire and its mirror images within [-margin, size + margin)
                first = max(-1 - hi, -margin) if lo <= margin - 1 else lo
                last = min(2 * size - 1 - lo, size + margin - 1) if hi >= size - margin else hi
            else:
                idx = _reflect_index(-margin, size + margin, size)
                on = np.flatnonzero((idx >= lo) & (idx <= hi)) - margin
                first, last = int(on[0]), int(on[-1])
            out += [
                max(first - lv.support, -margin) + pad,
                min(last + lv.support + 1, size + margin) + pad,
            ]
        self._regions[k] = (out[0], out[1], out[2], out[3])
        return self._regions[k]

    def _octave_base(self, octave: int, top: int = -1) -> tuple[np.ndarray, int, int]:
        """The mirrored image halved ``octave`` times: (array, first column, first row).

        Its region covers the levels of the octave up to ``top`` (or as built before) plus their
        construction reach; values inside a level's region do not depend on it.
        """
        if octave in self._bases and top <= self._bases[octave][3]:
            return self._bases[octave][:3]
        for k in [k for k in self._chains if _LEVELS[k].octave == octave]:
            del self._chains[k]  # rebuilt over the larger region
        hc = 1 << octave
        pad = _OCTAVE_PAD[octave]
        ks = [k for k, lv in enumerate(_LEVELS) if lv.octave == octave and k <= top]
        boxes = [(self._region(k), _LEVELS[k].support + hc) for k in ks]
        x0 = min(b[0] - g for b, g in boxes) // hc * hc
        y0 = min(b[2] - g for b, g in boxes) // hc * hc
        x1 = -(-max(b[1] + g for b, g in boxes) // hc) * hc
        y1 = -(-max(b[3] + g for b, g in boxes) // hc) * hc
        arr = self._extended(x0 - pad, x1 - pad, y0 - pad, y1 - pad)
        for _ in range(octave):
            arr = cv2.pyrDown(arr, borderType=cv2.BORDER_REPLICATE)
        self._bases[octave] = (arr, x0 // hc, y0 // hc, top)
        return arr, x0 // hc, y0 // hc

    def _extended(self, x0: int, x1: int, y0: int, y1: int) -> np.ndarray:
        """The mirrored image over pixels ``[x0, x1) x [y0, y1)`` (may leave the image), float32."""
        w, h = self.width, self.height
        cx0, cx1, cy0, cy1 = max(x0, 0), min(x1, w), max(y0, 0), min(y1, h)
        left, right, top, bottom = cx0 - x0, x1 - cx1, cy0 - y0, y1 - cy1
        if cx1 - cx0 >= max(left, right, 1) and cy1 - cy0 >= max(top, bottom, 1):
            crop = self.u8[cy0:cy1, cx0:cx1]
            if left or right or top or bottom:
                crop = cv2.copyMakeBorder(crop, top, bottom, left, right, cv2.BORDER_REFLECT)
            return crop.astype(np.float32)
        rows = _reflect_index(y0, y1, h)
        cols = _reflect_index(x0, x1, w)
        return self.u8[rows[:, None], cols[None, :]].astype(np.float32)
