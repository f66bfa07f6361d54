"""The sim-to-real statistics: analytic frames with known answers."""

import numpy as np
import pytest

from sensors.errors import SensorError
from sensors.realism import (
    FrameScore,
    bootstrap_intervals,
    luma,
    pool,
    score_frame,
    signal_to_clutter,
    spectrum_slope,
)


def _power_law_image(n: int, alpha: float, seed: int) -> np.ndarray:
    """Gaussian noise whose power spectrum is exactly |f|^-alpha (random phases)."""
    rng = np.random.default_rng(seed)
    fy = np.fft.fftfreq(n)[:, None]
    fx = np.fft.fftfreq(n)[None, :]
    f = np.hypot(fy, fx)
    f[0, 0] = 1.0
    amplitude = f ** (-alpha / 2.0)
    amplitude[0, 0] = 0.0
    spectrum = amplitude * (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n)))
    return np.real(np.fft.ifft2(spectrum))


@pytest.mark.parametrize("alpha", [1.0, 2.0, 3.0])
def test_spectrum_slope_recovers_a_known_power_law(alpha):
    """Images drawn with P(f) ~ f^-alpha: the median estimate over 8 is within 0.15 of alpha.

    The Hann window leaks a little power from low to high frequencies, which flattens the
    steepest spectra; at alpha = 3 the bias is measured at ~0.1.
    """
    est = [spectrum_slope(_power_law_image(256, alpha, s)) for s in range(8)]
    assert np.median(est) == pytest.approx(alpha, abs=0.15)


def test_spectrum_slope_of_white_noise_is_flat_and_small_images_are_skipped():
    rng = np.random.default_rng(0)
    assert abs(spectrum_slope(rng.normal(size=(240, 320)))) < 0.1
    assert spectrum_slope(rng.normal(size=(20, 300))) is None
    assert spectrum_slope(np.zeros((64, 64))) is None
    with pytest.raises(SensorError, match="need"):
        spectrum_slope(np.zeros((4, 4, 3)))


def test_score_frame_counts_by_hand():
    seg = np.zeros((40, 40), bool)
    mask = np.zeros((40, 40), bool)
    mask[10:20, 10:20] = True  # 100 px of fire
    seg[12:22, 10:20] = True  # 80 px on the fire, 20 px just below it (inside the 5 px margin)
    seg[35:37, 35:37] = True  # a 4 px blob far away: a false blob
    s = score_frame(seg, mask)
    assert (s.fire, s.mask_px, s.tp_px, s.hit, s.false_blob) == (True, 100, 80, True, True)
    # the dilated mask (disc of radius 5) leaves outside everything but 20 x 20 minus corners
    assert s.fp_px == 4
    assert s.outside_px == 40 * 40 - int(np.count_nonzero(_disc_dilated(mask, 5)))
    none = score_frame(np.zeros((40, 40), bool), None)
    assert (none.fire, none.hit, none.false_blob, none.fp_px) == (False, None, False, 0)
    touching = np.zeros((40, 40), bool)
    touching[18:30, 15:16] = True  # one blob reaching into the mask: no false blob
    assert not score_frame(touching, mask).false_blob
    with pytest.raises(SensorError, match="mask: shape"):
        score_frame(seg, mask[:10])


def _disc_dilated(mask, r):
    """Reference dilation by a Euclidean disc, brute force."""
    out = np.zeros_like(mask)
    ys, xs = np.nonzero(mask)
    yy, xx = np.mgrid[0 : mask.shape[0], 0 : mask.shape[1]]
    for y, x in zip(ys, xs, strict=True):
        out |= (yy - y) ** 2 + (xx - x) ** 2 <= r * r
    return out


def test_signal_to_clutter_of_a_known_background():
    counts = np.zeros((50, 50))
    counts[:, ::2] = 100.0  # background columns alternate 100 and 200
    counts[:, 1::2] = 200.0
    fire = np.zeros((50, 50), bool)
    fire[20:25, :] = True  # a band of whole rows: the background, rows 0-16 and 28-49 (the
    counts[fire] = 150.0  # band dilated by 3 px left out), is half 100, half 200: median
    counts[22, 22] = 1000.0  # 150, MAD 50
    scr, exceeds = signal_to_clutter(counts, fire)
    assert scr == pytest.approx((1000.0 - 150.0) / (1.4826 * 50.0))
    assert exceeds is False
    counts[0, 0] = 1000.0
    assert signal_to_clutter(counts, fire)[1] is True
    assert signal_to_clutter(counts, np.zeros_like(fire)) == (None, None)
    flat = np.full((50, 50), 7.0)
    flat[22, 22] = 9.0
    assert signal_to_clutter(flat, fire) == (None, False)  # no noise: undefined


def test_saturated_core_and_luma():
    rgb = np.zeros((10, 10, 3), np.uint8)
    rgb[:5] = (255, 240, 231)  # saturated: min 231
    rgb[5:] = (255, 240, 229)
    mask = np.ones((10, 10), bool)
    s = score_frame(np.zeros((10, 10), bool), mask, image=rgb)
    assert s.saturated_px == 50
    assert luma(rgb)[0, 0] == pytest.approx(0.299 * 255 + 0.587 * 240 + 0.114 * 231)
    assert pool([s])["saturated_core_fraction"] == 0.5


def test_pool_and_bootstrap():
    a = FrameScore(True, 100, 50, 900, 9, True, False, 2.0)
    b = FrameScore(True, 300, 300, 700, 0, True, True, 3.0)
    c = FrameScore(False, 0, 0, 1000, 10, None, True, 1.0)
    p = pool([a, b, c])
    assert p["pixel_tpr"] == pytest.approx(350 / 400)
    assert p["pixel_fpr"] == pytest.approx(19 / 2600)
    assert p["frame_hit_rate"] == 1.0
    assert p["false_blob_frame_rate"] == pytest.approx(2 / 3)
    assert p["spectrum_slope"] == 2.0
    units = [[a], [b], [c], [a, c]]
    ci = bootstrap_intervals(units, "visual", np.random.default_rng(0), 500)
    again = bootstrap_intervals(units, "visual", np.random.default_rng(0), 500)
    assert ci == again
    lo, hi = ci["pixel_tpr"]
    assert lo <= pool([a, b, c, a, c])["pixel_tpr"] <= hi
    assert lo >= 0.5 - 1e-12 and hi <= 1.0  # bounded by the units' own rates
    assert bootstrap_intervals([[a]], "ir", np.random.default_rng(0))["scr_median"] is None


def test_bootstrap_resamples_units_not_frames():
    """Ten perfect frames in one clip, one missed frame in another: drawing clips, the pooled
    TPR is 0, 1000/1100 or 1 (a quarter of the draws each end), so the 95 % interval is [0, 1];
    drawing frames it would hug 0.91."""
    hit = FrameScore(True, 100, 100, 900, 0, True, False)
    miss = FrameScore(True, 100, 0, 900, 0, False, False)
    ci = bootstrap_intervals([[hit] * 10, [miss]], "visual", np.random.default_rng(3), 400)
    assert ci["pixel_tpr"] == [0.0, 1.0]


def test_ir_pooling_of_scr_and_hot_background():
    frames = [
        FrameScore(True, 4, 4, 90, 0, True, False, None, None, scr, ex)
        for scr, ex in ((1.0, True), (2.0, False), (3.0, False))
    ]
    frames.append(FrameScore(False, 0, 0, 100, 0, None, False))  # no fire: not in the SCR
    p = pool(frames, "ir")
    assert p["scr_median"] == 2.0 and p["scr_p10"] == pytest.approx(1.2)
    assert p["bg_exceeds_fire_rate"] == pytest.approx(1 / 3)
