"""Image statistics that compare a segmenter's behaviour on real and synthetic frames.

``firebench realcheck`` (:mod:`scenarios.realcheck`) runs one segmenter over labelled real
footage and over synthetic frames of a scenario and reports the same numbers for both. This
module holds those numbers as pure functions of one frame (its image, the segmenter's mask and
the labelled fire mask), plus the pooling of many frames; nothing here knows where a frame came
from.

Per frame (:func:`score_frame`), with ``M`` the labelled fire mask and ``D`` that mask dilated
by ``dilate_px`` (5: a labelled outline is a few pixels off the flame's edge, and a
segmenter's clean-up moves edges by about as much):

* true-positive pixels ``|S & M|`` over ``|M|`` (``pixel_tpr`` when pooled);
* false-positive pixels ``|S & ~D|`` over ``|~D|`` (``pixel_fpr``);
* a *hit* when a fire frame (``M`` not empty) has a segmented pixel inside ``D``;
* a *false blob* when an 8-connected component of ``S`` lies wholly outside ``D``.

Appearance, independent of the segmenter:

* :func:`spectrum_slope`: ``alpha`` in ``P(f) ~ f^-alpha`` of the radially averaged power
  spectrum of the frame's luma (or IR counts) under a 2-D Hann window, fitted by least
  squares in log-log from 4 cycles per image up to ``min(H, W) / 4``. Natural images have
  ``alpha`` near 2 (van der Schaaf and van Hateren, *Vision Research* 36, 1996: 1.88 +-
  0.43 over 276 images); a rendering that lacks fine texture has a steeper spectrum, one
  whose noise is white a flatter one.
* :func:`saturated_core` (visual): mask pixels with ``min(R, G, B) >= 230``. A real flame's
  core saturates the sensor (the white core of fire photographs); a flame rendered as a flat
  orange does not.
* :func:`signal_to_clutter` (IR): ``(fire peak - background median) / (1.4826 MAD)`` of the
  background, everything outside the fire boxes dilated by 3 px (the MAD scaled to a
  Gaussian's standard deviation); and whether some background pixel is at least as hot as the
  fire's peak (a saturated sensor, or a hotter object in view).

Pooled (:func:`pool`): pixel rates as ratios of summed counts, frame rates as means over the
frames they apply to, ``spectrum_slope`` as the median over frames, ``scr_median`` and
``scr_p10`` as the median and 10th percentile over fire frames.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from sensors.errors import SensorError

SATURATION_LEVEL = 230  # min(R, G, B) at or above which a pixel counts as saturated
MATCH_DILATE_PX = 5  # the labelled mask's tolerance for pixel_fpr, hits and false blobs
BACKGROUND_DILATE_PX = 3  # IR: the fire boxes' margin left out of the background


@dataclass(frozen=True)
class FrameScore:
    """One frame's counts (module docstring); ``None`` where a statistic does not apply."""

    fire: bool
    mask_px: int
    tp_px: int
    outside_px: int
    fp_px: int
    hit: bool | None
    false_blob: bool
    spectrum_slope: float | None = None
    saturated_px: int | None = None
    scr: float | None = None
    bg_exceeds_fire: bool | None = None


def _bool_mask(name: str, m: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    m = np.asarray(m)
    if m.shape != shape:
        raise SensorError(f"{name}: shape {m.shape} differs from the image's {shape}")
    return m.astype(bool)


def _dilate(mask: np.ndarray, px: int) -> np.ndarray:
    """Pixels within Euclidean distance ``px`` of the mask (a disc-shaped dilation)."""
    if px <= 0 or not mask.any():
        return mask.copy()
    yy, xx = np.mgrid[-px : px + 1, -px : px + 1]
    k = (yy * yy + xx * xx <= px * px).astype(np.uint8)
    return cv2.dilate(mask.astype(np.uint8), k).astype(bool)


def luma(rgb: np.ndarray) -> np.ndarray:
    """BT.601 luma ``0.299 R + 0.587 G + 0.114 B`` of an (H, W, 3) uint8 image, float64."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise SensorError(f"rgb: need (H, W, 3), got {rgb.shape}")
    f = rgb.astype(np.float64)
    return 0.299 * f[..., 0] + 0.587 * f[..., 1] + 0.114 * f[..., 2]


def spectrum_slope(image: np.ndarray) -> float | None:
    """``alpha`` of the frame's radially averaged power spectrum (module docstring).

    Args:
        image: (H, W) luma or counts, any real dtype.

    Returns:
        ``alpha`` (positive for a spectrum falling with frequency), or None when the image is
        too small for the fit range (``min(H, W) < 32``) or flat.
    """
    img = np.asarray(image, dtype=np.float64)
    if img.ndim != 2:
        raise SensorError(f"image: need (H, W), got {img.shape}")
    h, w = img.shape
    n = min(h, w)
    if n < 32:
        return None
    win = np.outer(np.hanning(h), np.hanning(w))
    f = np.fft.fft2((img - img.mean()) * win)
    power = (f.real**2 + f.imag**2).ravel()
    fy = np.fft.fftfreq(h)[:, None]  # cycles per pixel
    fx = np.fft.fftfreq(w)[None, :]
    radius = (np.hypot(fy, fx) * n).ravel()  # cycles per image (of the shorter side)
    bins = np.floor(radius + 0.5).astype(np.intp)  # rings one cycle per image wide
    lo, hi = 4, n // 4
    keep = (bins >= lo) & (bins <= hi)
    sums = np.bincount(bins[keep], weights=power[keep], minlength=hi + 1)[lo:]
    counts = np.bincount(bins[keep], minlength=hi + 1)[lo:]
    ok = (counts > 0) & (sums > 0)
    if ok.sum() < 3:
        return None
    freq = np.arange(lo, hi + 1)[ok].astype(np.float64)
    p = sums[ok] / counts[ok]
    slope = np.polyfit(np.log(freq), np.log(p), 1)[0]
    return float(-slope)


def saturated_core(rgb: np.ndarray, mask: np.ndarray) -> int:
    """Pixels of ``mask`` whose ``min(R, G, B) >= 230`` (:data:`SATURATION_LEVEL`)."""
    rgb = np.asarray(rgb)
    m = _bool_mask("mask", mask, rgb.shape[:2])
    return int((rgb.min(axis=2)[m] >= SATURATION_LEVEL).sum())


def signal_to_clutter(counts: np.ndarray, fire: np.ndarray) -> tuple[float | None, bool | None]:
    """IR fire peak against the background (module docstring): ``(scr, bg_exceeds_fire)``.

    Args:
        counts: (H, W) IR counts.
        fire: (H, W) bool, the fire boxes (or mask).

    Returns:
        None for both when ``fire`` is empty or covers the frame; ``scr`` is None (undefined,
        left out of the pooled SCR) when the background's MAD is 0, a background without
        noise.
    """
    c = np.asarray(counts, dtype=np.float64)
    f = _bool_mask("fire", fire, c.shape)
    background = ~_dilate(f, BACKGROUND_DILATE_PX)
    if not f.any() or not background.any():
        return None, None
    peak = float(c[f].max())
    bg = c[background]
    med = float(np.median(bg))
    mad = float(np.median(np.abs(bg - med)))
    scr = (peak - med) / (1.4826 * mad) if mad > 0 else None
    return scr, bool(bg.max() >= peak)


def score_frame(
    segmented: np.ndarray,
    mask: np.ndarray | None,
    *,
    image: np.ndarray | None = None,
    kind: str = "visual",
) -> FrameScore:
    """Score one frame (module docstring).

    Args:
        segmented: (H, W) bool, the segmenter's fire mask.
        mask: (H, W) bool, the labelled fire (for IR: the fire boxes); None or empty for a
            frame without fire.
        image: the frame, for the appearance statistics: (H, W, 3) uint8 RGB (visual) or
            (H, W) counts (IR); None leaves them out.
        kind: ``"visual"`` or ``"ir"``.
    """
    if kind not in ("visual", "ir"):
        raise SensorError(f"kind: 'visual' or 'ir', got {kind!r}")
    s = np.asarray(segmented).astype(bool)
    if s.ndim != 2:
        raise SensorError(f"segmented: need (H, W), got {s.shape}")
    m = np.zeros_like(s) if mask is None else _bool_mask("mask", mask, s.shape)
    d = _dilate(m, MATCH_DILATE_PX)
    fire = bool(m.any())
    outside = ~d
    n, labels = cv2.connectedComponents(s.view(np.uint8), connectivity=8)
    false_blob = False
    if n > 1:
        touching = np.unique(labels[s & d])
        false_blob = bool(np.setdiff1d(np.arange(1, n), touching).size)
    slope = sat = scr = exceeds = None
    if image is not None:
        img = np.asarray(image)
        if img.shape[:2] != s.shape:
            raise SensorError(f"image: shape {img.shape[:2]} differs from the mask's {s.shape}")
        if kind == "visual":
            slope = spectrum_slope(luma(img))
            sat = saturated_core(img, m) if fire else None
        else:
            slope = spectrum_slope(img)
            scr, exceeds = signal_to_clutter(img, m) if fire else (None, None)
    return FrameScore(
        fire=fire,
        mask_px=int(m.sum()),
        tp_px=int((s & m).sum()),
        outside_px=int(outside.sum()),
        fp_px=int((s & outside).sum()),
        hit=bool((s & d).any()) if fire else None,
        false_blob=false_blob,
        spectrum_slope=slope,
        saturated_px=sat,
        scr=scr,
        bg_exceeds_fire=exceeds,
    )


VISUAL_METRICS = (
    "pixel_tpr",
    "pixel_fpr",
    "frame_hit_rate",
    "false_blob_frame_rate",
    "spectrum_slope",
    "saturated_core_fraction",
)
IR_METRICS = (
    "pixel_tpr",
    "pixel_fpr",
    "frame_hit_rate",
    "false_blob_frame_rate",
    "spectrum_slope",
    "scr_median",
    "scr_p10",
    "bg_exceeds_fire_rate",
)


def pool(scores: Sequence[FrameScore], kind: str = "visual") -> dict[str, float | None]:
    """The metrics of many frames (module docstring); None where no frame applies."""
    fire = [s for s in scores if s.fire]
    mask_px = sum(s.mask_px for s in fire)
    outside = sum(s.outside_px for s in scores)
    slopes = [s.spectrum_slope for s in scores if s.spectrum_slope is not None]
    out: dict[str, float | None] = {
        "pixel_tpr": sum(s.tp_px for s in fire) / mask_px if mask_px else None,
        "pixel_fpr": sum(s.fp_px for s in scores) / outside if outside else None,
        "frame_hit_rate": float(np.mean([s.hit for s in fire])) if fire else None,
        "false_blob_frame_rate": float(np.mean([s.false_blob for s in scores])) if scores else None,
        "spectrum_slope": float(np.median(slopes)) if slopes else None,
    }
    if kind == "visual":
        sat = [s for s in fire if s.saturated_px is not None]
        px = sum(s.mask_px for s in sat)
        out["saturated_core_fraction"] = sum(s.saturated_px for s in sat) / px if px else None
    else:
        scr = np.array([s.scr for s in fire if s.scr is not None], dtype=np.float64)
        ex = [s.bg_exceeds_fire for s in fire if s.bg_exceeds_fire is not None]
        out["scr_median"] = float(np.median(scr)) if scr.size else None
        out["scr_p10"] = float(np.percentile(scr, 10)) if scr.size else None
        out["bg_exceeds_fire_rate"] = float(np.mean(ex)) if ex else None
    return out


def bootstrap_intervals(
    units: Sequence[Sequence[FrameScore]],
    kind: str,
    rng: np.random.Generator,
    n_resamples: int = 1000,
) -> dict[str, list[float] | None]:
    """95 % percentile-bootstrap intervals of :func:`pool`'s metrics, resampling ``units``.

    A unit is a clip (its frames are correlated) or a single image; the units are drawn with
    replacement ``n_resamples`` times and the pooled metric's 2.5 and 97.5 percentiles taken
    over the resamples that define it. None for a metric no resample defines, or with fewer
    than 2 units.
    """
    names = VISUAL_METRICS if kind == "visual" else IR_METRICS
    if len(units) < 2:
        return dict.fromkeys(names)
    draws: dict[str, list[float]] = {k: [] for k in names}
    for _ in range(n_resamples):
        pick = rng.integers(0, len(units), len(units))
        pooled = pool([s for i in pick for s in units[i]], kind)
        for k in names:
            v = pooled[k]
            if v is not None and np.isfinite(v):
                draws[k].append(v)
    return {
        k: [float(np.percentile(v, 2.5)), float(np.percentile(v, 97.5))] if v else None
        for k, v in draws.items()
    }
