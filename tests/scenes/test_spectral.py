"""Visible-band radiometry: Planck's law against the Stefan-Boltzmann and Wien constants, the
CIE data against published chromaticities, the camera fit against the eye's colours."""

import math

import numpy as np
import pytest

from scenes import spectral as sp
from sensors.colour import NIKON_D5100, load_sensitivities

STEFAN_BOLTZMANN = 5.670374419e-8  # W m^-2 K^-4, CODATA 2018
WIEN_NM_K = 2.897771955e6  # nm K, CODATA 2018


@pytest.mark.parametrize("t_k", [800.0, 1373.15, 5772.0])
def test_planck_integrates_to_stefan_boltzmann(t_k):
    lam = np.geomspace(50.0, 2e6, 400_001)  # nm
    b = sp.planck_spectral_radiance(lam, t_k)
    total = float(np.sum(0.5 * (b[1:] + b[:-1]) * np.diff(lam)))
    assert total == pytest.approx(STEFAN_BOLTZMANN * t_k**4 / math.pi, rel=1e-4)


@pytest.mark.parametrize("t_k", [1000.0, 3000.0, 6000.0])
def test_planck_peaks_at_wien(t_k):
    lam = np.linspace(100.0, 10_000.0, 990_001)
    peak = lam[np.argmax(sp.planck_spectral_radiance(lam, t_k))]
    assert peak == pytest.approx(WIEN_NM_K / t_k, abs=0.02)


def test_planck_rejects_bad_input():
    with pytest.raises(sp.SpectralError, match="temperature_k"):
        sp.planck_spectral_radiance(500.0, -1.0)
    with pytest.raises(sp.SpectralError, match="wavelength_nm"):
        sp.planck_spectral_radiance(np.nan, 1000.0)


def test_cie_data_give_the_published_chromaticities():
    # CIE illuminant A (a Planckian radiator at 2856 K): x = 0.44757, y = 0.40745 (CIE 015).
    a = sp.planck_spectral_radiance(sp.WAVELENGTHS_NM, 2856.0)
    assert sp.xy_chromaticity(a) == pytest.approx([0.44757, 0.40745], abs=3e-4)
    # The equal-energy stimulus E lies at (1/3, 1/3): the three functions have equal areas.
    assert sp.xy_chromaticity(np.ones_like(sp.WAVELENGTHS_NM)) == pytest.approx(
        [1 / 3, 1 / 3], abs=1e-3
    )
    # y-bar peaks at 555 nm with value 1.
    assert sp.WAVELENGTHS_NM[np.argmax(sp.CIE_1931_XYZ[:, 1])] == 555.0
    assert sp.CIE_1931_XYZ[:, 1].max() == pytest.approx(1.0, abs=1e-3)


def test_solar_spectrum_is_daylight():
    # The direct beam of ASTM G173 is a warm daylight: its chromaticity lies on the daylight
    # side of the Planckian locus between 5000 and 6000 K, and its illuminance is near the
    # 100 klx of a clear sky's sun (AM 1.5 direct normal, about 900 W m^-2 in all).
    xy = sp.xy_chromaticity(sp.SOLAR_DIRECT_W_M2_NM)
    xy_5000 = sp.xy_chromaticity(sp.planck_spectral_radiance(sp.WAVELENGTHS_NM, 5000.0))
    xy_6000 = sp.xy_chromaticity(sp.planck_spectral_radiance(sp.WAVELENGTHS_NM, 6000.0))
    assert xy_6000[0] < xy[0] < xy_5000[0]
    lux = math.pi * sp.SUN_WHITE_LUMINANCE_CD_M2
    assert 85_000 < lux < 110_000
    assert np.all(sp.SOLAR_GLOBAL_W_M2_NM >= sp.SOLAR_DIRECT_W_M2_NM)


def test_sensor_data_are_the_published_curves():
    s = NIKON_D5100.sensitivities
    assert s.max(axis=0) == pytest.approx([1.0, 1.0, 1.0])  # each channel normalised to 1
    peaks = sp.WAVELENGTHS_NM[np.argmax(s, axis=0)]
    assert list(peaks) == [595.0, 530.0, 460.0]
    assert s[sp.WAVELENGTHS_NM > 700].max() < 0.01  # the IR-cut filter


def test_load_sensitivities_names_the_file(tmp_path):
    bad = tmp_path / "ssf.csv"
    bad.write_text("wavelength_nm,r,g,b\n400,1,1,1\n")
    with pytest.raises(ValueError, match=r"ssf\.csv"):
        load_sensitivities(bad)


def test_response_balances_the_sun_and_keeps_neutrals():
    r = NIKON_D5100
    white = sp.SOLAR_DIRECT_W_M2_NM / math.pi
    assert r.raw(white) == pytest.approx([1.0, 1.0, 1.0], rel=1e-12)
    assert r.colour_matrix.sum(axis=1) == pytest.approx([1.0, 1.0, 1.0], rel=1e-12)
    grey = 0.18 * white
    assert r.colour_matrix @ r.raw(grey) == pytest.approx([0.18] * 3, rel=1e-9)
    # a linear-sRGB albedo maps back to itself through the camera
    albedo = np.array([0.3, 0.2, 0.1])
    assert r.colour_matrix @ r.raw_of_linear_srgb(albedo) == pytest.approx(albedo, rel=1e-9)


@pytest.mark.parametrize("t_k", [1200.0, 1600.0, 2000.0, 3000.0, 5000.0, 6500.0, 10_000.0])
def test_camera_colour_of_black_bodies_is_close_to_the_eye(t_k):
    # The reference: the CIE colour of the spectrum, von Kries-adapted to the sun (the white
    # the camera is balanced for). A real camera is not colorimetric (the Luther condition
    # fails), so the fit leaves a residual; bound it in rgb chromaticity. Measured: 0.050 at
    # 1200 K, 0.030 at 1600 K, 0.022 at 2000 K, at most 0.014 from 3000 K.
    cmf_srgb = sp.CIE_1931_XYZ @ sp.XYZ_TO_LINEAR_SRGB.T
    white = sp.SOLAR_DIRECT_W_M2_NM / math.pi
    b = sp.planck_spectral_radiance(sp.WAVELENGTHS_NM, t_k)
    target = (b @ cmf_srgb) / (white @ cmf_srgb)
    cam = NIKON_D5100.colour_matrix @ NIKON_D5100.raw(b)
    bound = 0.06 if t_k < 1500 else 0.035 if t_k < 2500 else 0.02
    assert np.abs(cam / cam.sum() - target / target.sum()).max() < bound
    # and flames are red-dominant, then yellow, then white as they heat
    raw = NIKON_D5100.raw(b)
    if t_k <= 2000:
        assert raw[0] > raw[1] > raw[2]


def test_fit_rejects_bad_sensitivities():
    with pytest.raises(sp.SpectralError, match="shape"):
        sp.fit_spectral_response("x", np.ones((10, 3)))
    s = np.ones((sp.WAVELENGTHS_NM.size, 3))
    s[:, 2] = 0.0
    with pytest.raises(sp.SpectralError, match="does not respond"):
        sp.fit_spectral_response("x", s)
    s[:, 2] = -1.0
    with pytest.raises(sp.SpectralError, match=">= 0"):
        sp.fit_spectral_response("x", s)


def test_blackbody_table_matches_planck():
    table = sp.BlackbodyColourTable(NIKON_D5100)
    t = np.random.default_rng(0).uniform(900.0, 2900.0, 200)
    direct = NIKON_D5100.raw(sp.planck_spectral_radiance(sp.WAVELENGTHS_NM[None, :], t[:, None]))
    assert table.raw(t) == pytest.approx(direct, rel=2e-3)
    assert np.all(table.raw(np.array([100.0, 499.0])) == 0.0)
    # a 1373 K flame reads about an 18 % grey card in the sun's red: a daylight camera sees
    # wildland flames near the exposure of the ground, not far above it
    assert 0.1 < float(table.raw(1373.15)[0]) < 0.3


def test_effective_wavelengths_are_ordered():
    lam = sp.effective_wavelengths_nm(NIKON_D5100, 1400.0)
    assert 600 < lam[0] < 650 and 540 < lam[1] < 600 and 450 < lam[2] < 560
