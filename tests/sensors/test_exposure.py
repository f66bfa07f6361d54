"""Exposure, glare and motion: the camera equation, ISO 12232 metering, energy-conserving glare,
blur as long as the path, and an auto-exposed capture whose flames saturate as real ones do."""

import math

import numpy as np
import pytest

from scenes.cameras import CameraIntrinsics
from sensors.colour import NIKON_D5100
from sensors.errors import SensorError
from sensors.exposure import (
    ExposureControl,
    apply_glare,
    metered_luminance,
    motion_blur,
    next_exposure_s,
    unit_photon_rate,
)
from sensors.visual import DEFAULT_VISUAL, VisualCamera


def test_camera_equation_photon_rate():
    # Independent check: green channel photons of the unit white through f/2.8, 1.55 um.
    # E = pi T L / (4 N^2); the unit's green radiance is int (E_dn / pi) s_g over the band.
    from scenes.spectral import SOLAR_DIRECT_W_M2_NM, WAVELENGTHS_NM

    lam = WAVELENGTHS_NM * 1e-9
    s = NIKON_D5100.sensitivities[:, 1]
    photons_per_j = lam / (6.62607015e-34 * 299_792_458.0)
    radiance_photons = float(np.sum(SOLAR_DIRECT_W_M2_NM / math.pi * s * photons_per_j) * 5.0)
    want = math.pi * 0.9 * radiance_photons / (4 * 2.8**2) * (1.55e-6) ** 2
    got = unit_photon_rate(NIKON_D5100, 2.8, 1.55e-6, 0.9)
    assert got[1] == pytest.approx(want, rel=1e-9)
    assert 1e7 < got[1] < 1e8  # tens of millions of photons a second: a sunlit white
    # halving the aperture's diameter quarters the light
    assert unit_photon_rate(NIKON_D5100, 5.6, 1.55e-6, 0.9) == pytest.approx(got / 4)
    with pytest.raises(SensorError, match="f_number"):
        unit_photon_rate(NIKON_D5100, 0.0, 1e-6)


def test_metering_is_centre_weighted_and_the_target_is_iso_12232():
    c = ExposureControl()
    flat = np.full((60, 80, 3), 0.2, np.float32)
    assert metered_luminance(flat, c) == pytest.approx(0.2, rel=1e-5)
    bright_centre = flat.copy()
    bright_centre[20:40, 27:53] = 2.0
    bright_edge = flat.copy()
    bright_edge[:20, :26] = 2.0
    assert metered_luminance(bright_centre, c) > metered_luminance(bright_edge, c)
    t = next_exposure_s(0.2, 3e7, 10_000.0, c)
    assert 0.2 * 3e7 * t == pytest.approx(10_000.0 * 10.0 / 78.0)
    assert next_exposure_s(1e-9, 3e7, 10_000.0, c) == c.max_exposure_s
    assert next_exposure_s(1e9, 3e7, 10_000.0, c) == c.min_exposure_s


def test_glare_conserves_energy_and_spreads_a_halo():
    img = np.zeros((120, 160, 3), np.float32)
    img[58:62, 78:82] = 100.0
    out = apply_glare(img, 0.02, 2.0)
    assert out.sum() == pytest.approx(img.sum(), rel=0.02)
    assert out[60, 80, 0] < img[60, 80, 0]  # the core gives up what the halo gains
    ring = out[60, 100, 0]  # 20 px away: lit only by the tail
    assert ring > 0.0
    assert out[60, 90, 0] > ring > out[60, 150, 0] > 0.0  # falling with distance
    assert np.array_equal(apply_glare(img, 0.0, 2.0), img)


def test_motion_blur_smears_a_point_along_its_path():
    img = np.zeros((41, 41), np.float32)
    img[20, 20] = 1.0
    out = motion_blur(img, 8.0, 0.0)
    assert out.sum() == pytest.approx(1.0, rel=1e-5)
    row = out[20]
    lit = np.flatnonzero(row > 1e-3)
    assert lit.max() - lit.min() == pytest.approx(8, abs=1)
    assert np.all(out[:19] < 1e-6) and np.all(out[22:] < 1e-6)
    assert np.array_equal(motion_blur(img, 0.2, 0.1), img)


def _camera():
    k = CameraIntrinsics.from_hfov(60.0, 160, 120)
    return VisualCamera(DEFAULT_VISUAL, k, np.random.default_rng(0))


def test_auto_exposure_makes_an_average_scene_mid_grey_at_any_light():
    for level in (0.02, 0.15, 0.6):  # deep shade, an average sunlit scene, snow
        cam = _camera()
        scene = np.full((120, 160, 3), level, np.float32)
        for _ in range(2):
            img = cam.capture_radiance(scene).image
        centre = img[40:80, 50:110].astype(float).mean()
        # 10/78 of the full well, the sRGB curve on the fixed white: code ~ 100
        assert centre == pytest.approx(255 * ((10 / 78) ** (1 / 2.4) * 1.055 - 0.055), abs=12)


def test_a_flame_far_brighter_than_the_ground_saturates_and_glows():
    cam = _camera()
    scene = np.full((120, 160, 3), 0.12, np.float32)
    scene[50:70, 70:90] = (6.0, 2.5, 0.6)  # a 1500-1600 K flamelet core against grass
    img = None
    for _ in range(2):
        cap = cam.capture_radiance(scene)
        img = cap.image
    core = img[55:65, 75:85].astype(int)
    assert core[..., 0].min() == 255 and core[..., 1].min() == 255  # clipped yellow-white
    halo = img[60, 100].astype(int)  # 10 px beside it: the lens's glare lifts the ground
    far = img[60, 10].astype(int)
    assert halo.sum() > far.sum()
    assert cap.raw_dn.max() == DEFAULT_VISUAL.max_dn or cap.raw_dn.max() >= int(
        DEFAULT_VISUAL.gain_dn_per_e * DEFAULT_VISUAL.full_well_e
    )


def test_capture_radiance_rejects_bad_frames():
    cam = _camera()
    with pytest.raises(SensorError, match="radiance"):
        cam.capture_radiance(np.zeros((10, 10, 3), np.float32))
    bad = np.zeros((120, 160, 3), np.float32)
    bad[0, 0, 0] = np.nan
    with pytest.raises(SensorError, match="finite"):
        cam.capture_radiance(bad)
