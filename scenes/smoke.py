"""The smoke plume a visual camera sees: a translucent, turbulent, sun- and fire-lit volume.

**Where the smoke is.** A buoyant plume above a fire of heat release ``Q`` (kW) rises on
McCaffrey's plume-zone centreline velocity ``u(z) = 1.1 Q^(1/5) (z / Q^(2/5))^(-1/3)`` m/s
(McCaffrey 1979, NBSIR 79-1910; never below the wind's speed scale, see :func:`plume_path`)
and is carried downwind at the mean wind: its centreline at height ``z`` lies
``U t(z)`` downwind, ``t(z) = int dz / u``. Its radius grows by entrainment,
``b = b0 + 0.12 z`` (Morton, Taylor and Turner, Proc. R. Soc. A 234, 1956; the top-hat
spreading rate ``6 alpha / 5`` with ``alpha ~ 0.1``), from the flame's base radius.

**How much.** Smoke is made at ``y_s`` grams per gram of fuel burnt, the fuel burns at ``Q /
dH_c`` (``dH_c = 17.8 MJ/kg``, wood and vegetation; Babrauskas, SFPE Handbook, 2016) and
``y_s = 0.015`` (flaming wood, SFPE Handbook tables of smoke yields), so the plume carries
``m = y_s Q / dH_c`` g/s; over its cross-section ``pi b^2`` moving at ``u`` its mean mass
concentration is ``m / (u pi b^2)`` at the axis, falling as a Gaussian of 1/e radius ``b``
across the plume (the same mass flux as the top-hat); its extinction coefficient is ``K_m c``
with the mass-specific extinction ``K_m = 8.7 m^2/g`` of flaming smoke (Mulholland and
Croarkin, Fire Mater. 24, 2000). The field is modulated by a turbulence field (eddies of two
plume radii) as ``exp(0.5 a - 0.125)`` (lognormal, mean 1): the plume is patchy, not a cone.

**How it looks** (single scattering, per channel; the unit is :mod:`scenes.spectral`'s):
each step of a ray through the plume adds ``tau omega sigma ds (S_sun + S_sky + S_fire)``:

* the sun, ``p_HG(cos theta) tau_sun`` with Henyey-Greenstein's phase function of asymmetry
  ``g = 0.6`` and single-scattering albedo ``omega = 0.9`` (biomass-burning smoke at 550 nm:
  Reid, Koppmann, Eck and Eleuterio, Atmos. Chem. Phys. 5, 2005), ``tau_sun`` the plume's
  own transmittance towards the sun along the local radius (self-shadowing);
* the sky and the ground, each a hemisphere of mean radiance (the sky's level reading ``S``;
  the ground's ``rho_g (sin h + S)``), scattered on average isotropically: half of each;
* the fire from below: the flames as a source of radiant intensity ``I_c = L_flame A`` (their
  mean radiance times their projected area), ``I_c exp(-tau_r) / (pi r^2)`` at distance
  ``r`` in the unit (a white under the sun reads 1), times the phase function: the orange glow
  at the plume's base that colour rules take for fire in real footage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scenes.flame_field import TurbulenceField, march_box

__all__ = ["SmokeOptics", "SmokePlume", "plume_path"]

_SPREAD_RATE = 0.12  # db/dz (Morton, Taylor and Turner)
_HEAT_OF_COMBUSTION_KJ_G = 17.8  # kJ/g, wood and vegetation
_SMOKE_YIELD = 0.015  # g smoke / g fuel, flaming wood
_MASS_EXTINCTION_M2_G = 8.7  # m^2/g, flaming smoke (Mulholland and Croarkin 2000)
_SINGLE_SCATTERING_ALBEDO = 0.9
_ASYMMETRY = 0.6
_PATCHINESS = 0.5  # standard deviation of the log-concentration modulation
_TOP_M = 40.0  # the plume is rendered up to this height above the fire
_GROUND_ALBEDO = 0.11  # the land cover's mean (scenes.radiance)
_MIN_RISE_M_S = 0.5  # below this rise speed the path integral would stall (calm air)


def plume_path(
    z_m: np.ndarray, heat_release_kw: float, wind_m_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Centreline rise speed (m/s) and horizontal offset (m, (..., 2)) at heights above a fire.

    ``u(z) = 1.1 Q^(1/5) (z / Q^(2/5))^(-1/3)``, at least 0.5 m/s; the offset is
    ``U t(z)`` with ``t(z) = int_0^z dz' / u(z') = (3/4) z^(4/3) / (1.1 Q^(1/5) Q^(2/15))``
    (closed form of the integral; the floor on ``u`` is ignored there, a < 1 % effect below
    40 m for ``Q >= 100`` kW).
    """
    z = np.maximum(np.asarray(z_m, dtype=np.float64), 1e-3)
    q = max(float(heat_release_kw), 1.0)
    c = 1.1 * q**0.2 * (q**0.4) ** (1.0 / 3.0)  # u = c z^(-1/3)
    u = np.maximum(c * z ** (-1.0 / 3.0), _MIN_RISE_M_S)
    t = 0.75 * z ** (4.0 / 3.0) / c
    w = np.asarray(wind_m_s, dtype=np.float64)[:2]
    return u, t[..., None] * w


@dataclass(frozen=True)
class SmokeOptics:
    """One fire's smoke source now.

    Attributes:
        base_m: (3,) the fire's centre on the ground, world metres.
        base_radius_m: the plume's radius at the ground (the fire's), metres.
        flame_height_m: its flames' mean height (the plume is emitted above them), metres.
        heat_release_kw: heat release rate, kW.
        wind_m_s: (2,) mean wind, world m/s.
        fire_intensity: (3,) radiant intensity of the flames towards the plume, raw unit x m^2.
    """

    base_m: np.ndarray
    base_radius_m: float
    flame_height_m: float
    heat_release_kw: float
    wind_m_s: np.ndarray
    fire_intensity: np.ndarray


def _hg(cos_theta: np.ndarray, g: float = _ASYMMETRY) -> np.ndarray:
    """Henyey-Greenstein phase function, per steradian."""
    return (1.0 - g * g) / (4.0 * math.pi * (1.0 + g * g - 2.0 * g * cos_theta) ** 1.5)


class SmokePlume:
    """Ray-marches one fire's plume (module docstring).

    Args:
        rng: seeds the plume's turbulence (one draw).
        sun_direction: (3,) unit vector towards the sun.
        sky_level: (3,) the sky's reading on a level white (raw unit).
        samples: ray-march steps through the plume's bounding box.
    """

    def __init__(
        self,
        rng: np.random.Generator,
        sun_direction: np.ndarray,
        sky_level: np.ndarray,
        samples: int = 32,
    ) -> None:
        self._turbulence = TurbulenceField(rng)
        self._sun = np.asarray(sun_direction, dtype=np.float64)
        self._sky = np.asarray(sky_level, dtype=np.float32)
        self._samples = int(samples)

    def extinction(self, points_m: np.ndarray, time_s: float, src: SmokeOptics) -> np.ndarray:
        """Extinction coefficient (1/m) of the smoke at (..., 3) world points."""
        p = np.asarray(points_m, dtype=np.float64)
        z = p[..., 2] - src.base_m[2] - src.flame_height_m
        u, off = plume_path(np.maximum(z, 0.0), src.heat_release_kw, src.wind_m_s)
        centre = src.base_m[:2] + off
        r2 = ((p[..., :2] - centre) ** 2).sum(axis=-1)
        b = src.base_radius_m + _SPREAD_RATE * np.maximum(z, 0.0)
        mass = _SMOKE_YIELD * src.heat_release_kw / _HEAT_OF_COMBUSTION_KJ_G  # g/s
        conc = mass / (u * math.pi * b * b) * np.exp(-r2 / (b * b))
        nx, ny, nz = self._turbulence.shape
        scale = 2.0 * b
        q = np.stack(
            [
                (p[..., 0] - centre[..., 0]) / scale * nx * 0.5,
                (p[..., 1] - centre[..., 1]) / scale * ny * 0.5,
                (z - u * time_s) / scale * nz * 0.25,
            ],
            axis=-1,
        )
        a = self._turbulence.sample(q)[..., 0]
        patchy = np.exp(_PATCHINESS * a - 0.5 * _PATCHINESS**2)
        sigma = _MASS_EXTINCTION_M2_G * conc * patchy
        return np.where((z >= 0.0) & (z <= _TOP_M), sigma, 0.0)

    def box(self, src: SmokeOptics) -> tuple[np.ndarray, np.ndarray]:
        """The axis-aligned box that holds the plume up to its top (3 radii across)."""
        z = np.linspace(0.0, _TOP_M, 9)
        _, off = plume_path(z, src.heat_release_kw, src.wind_m_s)
        b = src.base_radius_m + _SPREAD_RATE * z
        lo_xy = (src.base_m[:2] + off - 3.0 * b[:, None]).min(axis=0)
        hi_xy = (src.base_m[:2] + off + 3.0 * b[:, None]).max(axis=0)
        z0 = src.base_m[2] + src.flame_height_m
        return np.array([*lo_xy, z0]), np.array([*hi_xy, z0 + _TOP_M])

    def trace(
        self,
        origin_m: np.ndarray,
        directions: np.ndarray,
        max_range_m: np.ndarray,
        src: SmokeOptics,
        time_s: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """In-scattered radiance and transmittance of the plume along camera rays.

        Returns:
            ``(radiance, transmittance)``: (N, 3) float32 (the unit of :mod:`scenes.spectral`)
            and (N,) float32 (grey: soot-free smoke extinguishes nearly alike across the
            visible band; stated simplification).
        """
        o = np.asarray(origin_m, dtype=np.float64)
        d = np.asarray(directions, dtype=np.float64)
        n = d.shape[0]
        out = np.zeros((n, 3), np.float32)
        trans = np.ones(n, np.float32)
        lo, hi = self.box(src)
        hit, ds, pts = march_box(o, d, lo, hi, max_range_m, self._samples)
        if hit.size == 0:
            return out, trans
        # only within 3 radii of the axis is there smoke (e^-9 beyond): light those samples
        z = np.maximum(pts[..., 2] - src.base_m[2] - src.flame_height_m, 0.0)
        _, off = plume_path(z, src.heat_release_kw, src.wind_m_s)
        b = src.base_radius_m + _SPREAD_RATE * z
        near_axis = ((pts[..., :2] - src.base_m[:2] - off) ** 2).sum(axis=-1) < 9.0 * b**2
        sel = np.nonzero(near_axis)
        sigma = np.zeros(pts.shape[:-1])
        source = np.zeros((*pts.shape[:-1], 3))
        if sel[0].size:
            p_s = pts[sel]
            d_s = d[hit][sel[0]]
            sig = self.extinction(p_s, time_s, src)
            b_s = b[sel]
            sigma[sel] = sig
            # the sun: phase function and the plume's own shade along the local radius; the
            # unit white reads E / pi = 1 under the sun, so the sun's irradiance is pi units
            cos_sun = d_s @ self._sun  # light runs along -sun, to the camera along -d
            sun = math.pi * _hg(cos_sun) * np.exp(-sig * b_s)
            # sky above (its level reading S is its mean radiance) and the ground below, each
            # over a hemisphere, scattered isotropically on average: half of each
            amb = 0.5 * (self._sky + _GROUND_ALBEDO * (self._sun[2] + self._sky))
            # the fire below: inverse square from the flames' centre, through the plume's core
            src_pt = src.base_m + np.array([0.0, 0.0, 0.5 * src.flame_height_m])
            rel = p_s - src_pt
            r2 = np.maximum((rel**2).sum(axis=-1), 0.25)
            r = np.sqrt(r2)
            cos_fire = -(rel * d_s).sum(axis=-1) / r
            fire = (
                src.fire_intensity[None, :]
                * (_hg(cos_fire) * np.exp(-sig * np.minimum(r, b_s)) / r2)[:, None]
            )
            source[sel] = _SINGLE_SCATTERING_ALBEDO * (sun[:, None] + amb[None, :] + fire)
        step = sigma * ds[:, None]
        tau = np.exp(-np.cumsum(step, axis=1))
        before = np.concatenate([np.ones_like(tau[:, :1]), tau[:, :-1]], axis=1)
        out[hit] = (before[..., None] * (1.0 - np.exp(-step))[..., None] * source).sum(axis=1)
        trans[hit] = tau[:, -1]
        return out, trans
