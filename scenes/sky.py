"""The daylight sky: radiance by direction, consistent with the sun, in the camera's unit.

**Model.** Preetham, Shirley and Smits, "A practical analytic model for daylight" (SIGGRAPH
1999): the sky's luminance ``Y`` and CIE chromaticity ``(x, y)`` in a direction at zenith
angle ``theta`` and angle ``gamma`` from the sun follow Perez et al.'s all-weather
distribution ``F(theta, gamma) = (1 + A exp(B / cos theta)) (1 + C exp(D gamma) + E cos^2
gamma)``, normalised at the zenith, with coefficients linear in the atmospheric turbidity
``T`` (2: very clear, 3: clear, 6: hazy); the zenith luminance (kcd m^-2) and chromaticity are
the paper's fits in ``T`` and the sun's zenith angle. The coefficients below are the paper's
(its appendix), to four decimals.

**Units.** ``xyY`` becomes XYZ, then linear sRGB, then is von Kries-adapted to the sun's white
(each channel divided by that of the unit white: a white Lambertian under the direct sun,
:mod:`scenes.spectral`), then enters the camera through its inverse colour matrix, so a sky
pixel and a sunlit surface share one raw unit. The sky's irradiance on a surface is its
radiance integrated over the visible hemisphere (:meth:`SkyModel.irradiance_raw`); a white
Lambertian under the sky alone reads ``E / pi``.

**Brightness** (decision). Preetham's absolute luminance is known to overestimate measured
clear skies (Zotti, Wilkie and Purgathofer, "A critical review of the Preetham skylight
model", WSCG 2007); at a 50 degree sun and ``T = 3`` it gives 30 klx of diffuse horizontal
illuminance where clear skies measure about 14 klx. So the model's distribution and colours
are kept and its luminance is scaled so that the diffuse horizontal illuminance is the
measured clear-sky value ``E = 0.8 + 15.5 sin(h)^0.5`` klx at sun elevation ``h`` (the IES
daylight-availability fit for clear skies; IESNA Lighting Handbook, 9th ed., ch. 8),
:func:`clear_sky_diffuse_lux`.

**Below the horizon** the model is undefined; directions there take the horizon's radiance
at their azimuth (the airlight of :mod:`scenes.radiance`'s haze).

**Stated simplification.** The sun's spectrum at the ground is ASTM G173's (air mass 1.5)
whatever the elevation; the sky's brightness follows the elevation through Preetham's fits.
"""

from __future__ import annotations

import math

import numpy as np

from scenes.spectral import (
    CIE_1931_XYZ,
    SOLAR_DIRECT_W_M2_NM,
    XYZ_TO_LINEAR_SRGB,
    SpectralError,
    SpectralResponse,
)

__all__ = ["SkyModel", "clear_sky_diffuse_lux"]

_STEP_NM = 5.0
# Perez coefficients (A..E) as a T + b, for Y, x, y (Preetham et al. 1999, appendix).
_PEREZ = {
    "Y": ((0.1787, -1.4630), (-0.3554, 0.4275), (-0.0227, 5.3251), (0.1206, -2.5771),
          (-0.0670, 0.3703)),
    "x": ((-0.0193, -0.2592), (-0.0665, 0.0008), (-0.0004, 0.2125), (-0.0641, -0.8989),
          (-0.0033, 0.0452)),
    "y": ((-0.0167, -0.2608), (-0.0950, 0.0092), (-0.0079, 0.2102), (-0.0441, -1.6537),
          (-0.0109, 0.0529)),
}  # fmt: skip
# Zenith chromaticity: rows T^2, T, 1; columns theta_s^3, theta_s^2, theta_s, 1.
_ZENITH_X = np.array(
    [
        [0.00166, -0.00375, 0.00209, 0.0],
        [-0.02903, 0.06377, -0.03202, 0.00394],
        [0.11693, -0.21196, 0.06052, 0.25886],
    ]
)
_ZENITH_Y = np.array(
    [
        [0.00275, -0.00610, 0.00317, 0.0],
        [-0.04214, 0.08970, -0.04153, 0.00516],
        [0.15346, -0.26756, 0.06670, 0.26688],
    ]
)
_HORIZON_COS = math.cos(math.radians(89.0))  # directions lower than 89 deg take this zenith
_LUMINOUS_EFFICACY = 683.0  # lm/W at 555 nm (the definition of the candela)


def clear_sky_diffuse_lux(elevation_deg: float) -> float:
    """Measured diffuse horizontal illuminance of a clear sky, ``0.8 + 15.5 sin(h)^0.5`` klx."""
    return 1000.0 * (0.8 + 15.5 * math.sqrt(max(math.sin(math.radians(elevation_deg)), 0.0)))


def _hemisphere(steps: int):
    """Midpoint-rule directions and ``cos(theta) d omega`` weights over the upper hemisphere."""
    th = (np.arange(steps) + 0.5) * (0.5 * math.pi / steps)
    ph = (np.arange(4 * steps) + 0.5) * (2.0 * math.pi / (4 * steps))
    tt, pp = np.meshgrid(th, ph, indexing="ij")
    d = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], axis=-1)
    dw = np.sin(tt) * (0.5 * math.pi / steps) * (2.0 * math.pi / (4 * steps))
    return d, dw


def _perez(cos_theta, gamma, coeff) -> np.ndarray:
    a, b, c, d, e = coeff
    return (1.0 + a * np.exp(b / cos_theta)) * (
        1.0 + c * np.exp(d * gamma) + e * np.cos(gamma) ** 2
    )


class SkyModel:
    """Preetham's clear sky for one sun, as raw camera RGB (module docstring).

    Args:
        sun_direction: (3,) unit vector towards the sun, world ENU (z up); above the horizon.
        response: the camera.
        turbidity: atmospheric turbidity ``T`` in [1.7, 10] (the model's fitted range).

    Raises:
        SpectralError: for a sun at or below the horizon or a turbidity out of range.
    """

    def __init__(
        self, sun_direction: np.ndarray, response: SpectralResponse, turbidity: float = 3.0
    ) -> None:
        s = np.asarray(sun_direction, dtype=np.float64)
        if s.shape != (3,) or not np.all(np.isfinite(s)) or s[2] <= 0.0:
            raise SpectralError(f"sun_direction: need a (3,) vector above the horizon, got {s}")
        t = float(turbidity)
        if not 1.7 <= t <= 10.0:
            raise SpectralError(f"turbidity: must be in [1.7, 10], got {turbidity!r}")
        self.sun = s / np.linalg.norm(s)
        self.turbidity = t
        self.response = response
        theta_s = math.acos(min(self.sun[2], 1.0))
        self._coeff = {k: [a * t + b for a, b in v] for k, v in _PEREZ.items()}
        chi = (4.0 / 9.0 - t / 120.0) * (math.pi - 2.0 * theta_s)
        self.zenith_luminance_cd_m2 = 1000.0 * (
            (4.0453 * t - 4.9710) * math.tan(chi) - 0.2155 * t + 2.4192
        )
        tv = np.array([t * t, t, 1.0])
        th = np.array([theta_s**3, theta_s**2, theta_s, 1.0])
        self.zenith_xy = (float(tv @ _ZENITH_X @ th), float(tv @ _ZENITH_Y @ th))
        norm = {k: float(_perez(1.0, theta_s, c)) for k, c in self._coeff.items()}
        self._norm = norm
        white_xyz = _LUMINOUS_EFFICACY * (SOLAR_DIRECT_W_M2_NM / math.pi) @ CIE_1931_XYZ * _STEP_NM
        self._white_srgb = XYZ_TO_LINEAR_SRGB @ white_xyz  # the unit white, absolute
        self.zenith_luminance_cd_m2 *= (
            clear_sky_diffuse_lux(math.degrees(math.asin(self.sun[2]))) / self.illuminance_lux()
        )

    def xyY(self, directions: np.ndarray) -> np.ndarray:
        """(..., 3) chromaticity ``x, y`` and luminance ``Y`` (cd m^-2) of sky directions."""
        d = np.asarray(directions, dtype=np.float64)
        d = d / np.linalg.norm(d, axis=-1, keepdims=True)
        cos_t = np.maximum(d[..., 2], _HORIZON_COS)
        cos_g = np.clip(d @ self.sun, -1.0, 1.0)
        gamma = np.arccos(cos_g)
        out = np.empty((*d.shape[:-1], 3))
        zx, zy = self.zenith_xy
        out[..., 0] = zx * _perez(cos_t, gamma, self._coeff["x"]) / self._norm["x"]
        out[..., 1] = zy * _perez(cos_t, gamma, self._coeff["y"]) / self._norm["y"]
        out[..., 2] = (
            self.zenith_luminance_cd_m2 * _perez(cos_t, gamma, self._coeff["Y"]) / self._norm["Y"]
        )
        return out

    def raw(self, directions: np.ndarray) -> np.ndarray:
        """(..., 3) float32 raw camera RGB of the sky in ``directions`` (the module's unit)."""
        xyy = self.xyY(directions)
        x, y, lum = xyy[..., 0], xyy[..., 1], xyy[..., 2]
        xyz = np.stack([x / y * lum, lum, (1.0 - x - y) / y * lum], axis=-1)
        srgb = (xyz @ XYZ_TO_LINEAR_SRGB.T) / self._white_srgb
        return self.response.raw_of_linear_srgb(srgb).astype(np.float32)

    def irradiance_raw(self, normal: np.ndarray = (0.0, 0.0, 1.0), steps: int = 90) -> np.ndarray:
        """(3,) reading of a white Lambertian lit by the sky alone, ``(1 / pi) int L cos dw``.

        The integral runs over the sky hemisphere (midpoint rule: ``steps`` zenith rings of
        ``4 steps`` azimuths), the part the surface faces only; the ground below the horizon
        contributes nothing here (its reflection is second order).
        """
        n = np.asarray(normal, dtype=np.float64)
        n = n / np.linalg.norm(n)
        d, dw = _hemisphere(steps)
        w = (np.maximum(d @ n, 0.0) * dw)[..., None]
        return (self.raw(d).astype(np.float64) * w).sum(axis=(0, 1)) / math.pi

    def illuminance_lux(self, steps: int = 90) -> float:
        """Diffuse horizontal illuminance of the sky, lux (``int Y cos dw``)."""
        d, dw = _hemisphere(steps)
        return float((self.xyY(d)[..., 2] * d[..., 2] * dw).sum())
