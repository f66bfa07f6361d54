"""The daylight sky: Preetham's distribution (bright about the sun, blue at the zenith, white
at the horizon), the measured clear-sky illuminance, and the camera unit it is read in."""

import math

import numpy as np
import pytest

from scenes.sky import SkyModel, clear_sky_diffuse_lux
from scenes.spectral import (
    CIE_1931_XYZ,
    SOLAR_DIRECT_W_M2_NM,
    SUN_WHITE_LUMINANCE_CD_M2,
    XYZ_TO_LINEAR_SRGB,
    SpectralError,
)
from scenes.world import SunConfig
from sensors.colour import NIKON_D5100

SUN = SunConfig(azimuth_deg=150.0, elevation_deg=50.0).direction


def _dir(az_deg, el_deg):
    az, el = math.radians(az_deg), math.radians(el_deg)
    return np.array([math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el)])


def test_sky_is_brightest_about_the_sun_and_symmetric_about_its_vertical():
    sky = SkyModel(SUN, NIKON_D5100, 3.0)
    near = sky.xyY(_dir(150, 45))[2]
    opposite = sky.xyY(_dir(330, 40))[2]
    assert near > 2 * opposite
    for daz in (20, 60, 120):
        a = sky.xyY(_dir(150 + daz, 30))
        b = sky.xyY(_dir(150 - daz, 30))
        assert a == pytest.approx(b, rel=1e-9)
    # Perez's dark band lies about 90 degrees from the sun: darker than the zenith there
    dark = min(sky.xyY(_dir(330, el))[2] for el in (30, 40, 50))
    assert dark < sky.zenith_luminance_cd_m2


def test_clear_sky_is_blue_above_and_whiter_at_the_horizon():
    sky = SkyModel(SUN, NIKON_D5100, 3.0)
    x, y = sky.zenith_xy
    assert 0.22 < x < 0.30 and 0.22 < y < 0.31  # bluer than D65 (0.3127, 0.3290)
    zen = sky.raw(np.array([0.0, 0.0, 1.0]))
    hor = sky.raw(_dir(330, 2))
    assert zen[2] / zen[0] > 1.15 * hor[2] / hor[0]
    assert zen[2] > zen[1] > zen[0]
    # haze whitens the sky
    hazy = SkyModel(SUN, NIKON_D5100, 6.0).raw(np.array([0.0, 0.0, 1.0]))
    assert hazy[2] / hazy[0] < zen[2] / zen[0]


@pytest.mark.parametrize("elevation", [15.0, 40.0, 70.0])
def test_sky_light_in_the_camera_unit_matches_its_illuminance(elevation):
    # A white Lambertian under the sky alone reads (1/pi) int L cos dw in raw units. Back
    # through the colour matrix and the sun's white (absolute XYZ of the unit), its luminance
    # times pi is the sky's illuminance, to within the camera's departure from the eye.
    sky = SkyModel(SunConfig(elevation_deg=elevation).direction, NIKON_D5100, 3.0)
    e_lux = clear_sky_diffuse_lux(elevation)
    assert sky.illuminance_lux() == pytest.approx(e_lux, rel=1e-6)
    raw = sky.irradiance_raw()
    white_xyz = 683.0 * (SOLAR_DIRECT_W_M2_NM / math.pi) @ CIE_1931_XYZ * 5.0
    assert white_xyz[1] == pytest.approx(SUN_WHITE_LUMINANCE_CD_M2)
    srgb = (NIKON_D5100.colour_matrix @ raw) * (XYZ_TO_LINEAR_SRGB @ white_xyz)
    lum = (np.linalg.inv(XYZ_TO_LINEAR_SRGB) @ srgb)[1]
    assert lum * math.pi == pytest.approx(e_lux, rel=0.03)
    g = float(raw[1])
    # shade under a clear sky is 10-35 % of full sun on a level surface
    full = math.sin(math.radians(elevation)) + g
    assert 0.1 < g / full < 0.4


def test_clear_sky_illuminance_is_the_measured_fit():
    assert clear_sky_diffuse_lux(90.0) == pytest.approx(16_300.0)
    assert clear_sky_diffuse_lux(30.0) == pytest.approx(800 + 15_500 * math.sqrt(0.5))


def test_sky_rejects_bad_input():
    with pytest.raises(SpectralError, match="turbidity"):
        SkyModel(SUN, NIKON_D5100, 12.0)
    with pytest.raises(SpectralError, match="sun_direction"):
        SkyModel(np.array([1.0, 0.0, -0.1]), NIKON_D5100)
