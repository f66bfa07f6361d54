"""The smoke plume: McCaffrey's rise and the wind's drift, mass conserved through every height,
optically thick at the base and thinning above, brighter towards the sun, fire-lit below."""

import math

import numpy as np
import pytest

from scenes import smoke as sm

Q_KW = 3000.0
SRC = sm.SmokeOptics(
    base_m=np.array([0.0, 0.0, 0.0]),
    base_radius_m=1.25,
    flame_height_m=3.2,
    heat_release_kw=Q_KW,
    wind_m_s=np.array([2.0, 0.0]),
    fire_intensity=np.array([5.0, 2.0, 0.5]),
)
SUN = np.array([0.0, -math.cos(math.radians(40)), math.sin(math.radians(40))])  # from the south


def _plume(seed=0):
    return sm.SmokePlume(np.random.default_rng(seed), SUN, np.array([0.12, 0.18, 0.27]))


def test_rise_and_drift_follow_mccaffrey_and_the_wind():
    z = np.linspace(0.5, 40.0, 400)
    u, off = sm.plume_path(z, Q_KW, np.array([2.0, 1.0]))
    assert u == pytest.approx(1.1 * Q_KW**0.2 * (z / Q_KW**0.4) ** (-1 / 3), rel=1e-12)
    zz = np.linspace(1e-6, 40.0, 200_001)
    uu = 1.1 * Q_KW**0.2 * (zz / Q_KW**0.4) ** (-1 / 3)
    t_num = np.concatenate([[0.0], np.cumsum(0.5 * (1 / uu[1:] + 1 / uu[:-1]) * np.diff(zz))])
    assert off[-1, 0] == pytest.approx(2.0 * t_num[-1], rel=1e-3)
    assert off[-1, 1] == pytest.approx(1.0 * t_num[-1], rel=1e-3)


def test_mass_flux_is_conserved_at_every_height(monkeypatch):
    # Without the patchy modulation, the extinction integrated over a horizontal plane times
    # the rise speed is K_m times the smoke's mass flux y_s Q / dH_c, at any height.
    monkeypatch.setattr(sm, "_PATCHINESS", 0.0)
    plume = _plume()
    want = 8.7 * 0.015 * Q_KW / 17.8
    for z in (4.0, 10.0, 30.0):
        u, off = sm.plume_path(np.array(z), Q_KW, SRC.wind_m_s)
        b = 1.25 + 0.12 * z
        g = np.linspace(-4 * b, 4 * b, 401)
        gx, gy = np.meshgrid(g + float(off[0]), g + float(off[1]))
        pts = np.stack([gx, gy, np.full_like(gx, z + SRC.flame_height_m)], axis=-1)
        sigma = plume.extinction(pts, 0.0, SRC)
        flux = float(sigma.sum() * (g[1] - g[0]) ** 2 * u)
        assert flux == pytest.approx(want, rel=1e-3)


def _ray_across(plume, height, time_s=0.0, look=(0.0, 1.0, 0.0)):
    _, off = sm.plume_path(np.array(height), Q_KW, SRC.wind_m_s)
    z = SRC.flame_height_m + height
    d = np.asarray(look, float)
    d = d / np.linalg.norm(d)
    o = np.array([float(off[0]), 0.0, z]) - 60.0 * d
    return plume.trace(o, d[None], np.array([np.inf]), SRC, time_s)


def test_thick_near_the_source_thin_above():
    plume = _plume()
    trans = {
        h: np.mean([_ray_across(plume, h, t)[1][0] for t in np.arange(0, 6, 0.5)])
        for h in (1.0, 35.0)
    }
    assert trans[1.0] < 0.8  # optically thick near the source
    assert trans[35.0] > trans[1.0]
    assert 0.0 < trans[1.0] < 1.0


def test_forward_scattering_is_brighter_towards_the_sun():
    plume = _plume()
    towards = _ray_across(plume, 10.0, look=(0.0, -1.0, 0.0))[0][0]  # looking south, at the sun
    away = _ray_across(plume, 10.0, look=(0.0, 1.0, 0.0))[0][0]
    assert towards[1] > 1.5 * away[1]


def test_fire_light_reddens_the_base_of_the_plume():
    # The same rays with the fire's light and without: the flames' red-heavy intensity warms
    # the plume's base (measured: R/B up 60 % there) and much less 20 m up (under 15 %).
    import dataclasses

    plume = _plume()
    dark = dataclasses.replace(SRC, fire_intensity=np.zeros(3))

    def rb(src, h):
        _, off = sm.plume_path(np.array(h), Q_KW, src.wind_m_s)
        o = np.array([float(off[0]), -60.0, src.flame_height_m + h])
        rad, _ = plume.trace(o, np.array([[0.0, 1.0, 0.0]]), np.array([np.inf]), src, 0.0)
        return rad[0, 0] / rad[0, 2]

    assert rb(SRC, 0.5) > 1.12 * rb(dark, 0.5)
    assert rb(SRC, 20.0) < 1.02 * rb(dark, 20.0)
