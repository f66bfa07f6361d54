"""The flame volume: intermittency by definition, a turbulence field with the inertial-range
spectrum, puffing at 1.5 / sqrt(D), a steady core under flickering tips, white-yellow base
and red tips, and a ray integrator checked against the analytic slab."""

import math

import numpy as np
import pytest

from scenes import flame_field as ff
from scenes.spectral import BlackbodyColourTable, effective_wavelengths_nm
from sensors.colour import NIKON_D5100

TABLE = BlackbodyColourTable(NIKON_D5100)
LAMBDA = effective_wavelengths_nm(NIKON_D5100, 1400.0)
D_M = 2.0
Q_KW = 600.0 * math.pi * D_M**2 / 4.0
L_M = 0.235 * Q_KW**0.4 - 1.02 * D_M  # Heskestad
OPTICS = ff.FlameOptics(1373.15, 573.15, 0.8, D_M, Q_KW)
TONGUE = ff.FlameTongue(np.zeros(3), D_M / 2, L_M, np.zeros(2))


def test_intermittency_is_one_half_at_the_mean_flame_height():
    z = np.linspace(-0.5, 3.0, 36)
    i = ff.intermittency(z)
    ref = [0.5 * (1 + math.erf((1 - v) / (0.35 * math.sqrt(2)))) for v in z]
    assert i == pytest.approx(ref, abs=2e-7)
    assert ff.intermittency(1.0) == pytest.approx(0.5)
    assert np.all(np.diff(i) < 0)


def test_turbulence_field_is_unit_normal_periodic_with_an_inertial_range():
    field = ff.TurbulenceField(np.random.default_rng(3))
    g = field._grid
    assert g.mean(axis=(0, 1, 2)) == pytest.approx([0, 0], abs=1e-6)
    assert g.std(axis=(0, 1, 2)) == pytest.approx([1, 1], rel=1e-5)
    q = np.random.default_rng(4).uniform(-50, 50, (500, 3))
    period = np.array(field.shape, dtype=float)
    assert field.sample(q + period) == pytest.approx(field.sample(q), abs=1e-4)
    # 1-D spectrum along z, averaged over x, y: slope -5/3 in the inertial range, 1.5 to 4
    # cycles per puffing wavelength (lattice k = 6..16; nearer the vertical Nyquist limit the
    # horizontal lattice's own cut steepens it). Measured -1.55 to -1.68 over three seeds.
    spec = (np.abs(np.fft.rfft(g[..., 0], axis=2)) ** 2).mean(axis=(0, 1))
    k = np.arange(spec.size)
    sel = (k >= 6) & (k <= 16)
    slope = np.polyfit(np.log(k[sel]), np.log(spec[sel]), 1)[0]
    assert slope == pytest.approx(-5.0 / 3.0, abs=0.25)


def test_presence_probability_follows_the_intermittency_over_seeds():
    # Over 24 seeds, the share of (point, time) samples at height z with flame present equals
    # I(z); one seed's periodic field has few large modes, so the test averages seeds and
    # bounds the mean by 4 standard errors of the seed-to-seed scatter.
    rng = np.random.default_rng(0)
    for zeta in (0.5, 1.0, 1.4):
        shares = []
        for seed in range(24):
            vol = ff.FlameVolume(np.random.default_rng(seed), TABLE, LAMBDA)
            r = 0.3 * TONGUE.radius_m * np.sqrt(rng.uniform(0, 1, 400))
            a = rng.uniform(0, 2 * math.pi, 400)
            pts = np.stack([r * np.cos(a), r * np.sin(a), np.full(400, zeta * L_M)], axis=1)
            t = rng.uniform(0, 30, 400)
            shares.append(vol.field(pts, t, TONGUE, OPTICS)[0].mean())
        shares = np.array(shares)
        se = shares.std(ddof=1) / math.sqrt(shares.size)
        assert abs(shares.mean() - float(ff.intermittency(zeta))) < 4 * se + 0.01


def _presence_series(vol, zeta, fps=30.0, seconds=64.0):
    t = np.arange(0.0, seconds, 1.0 / fps)
    pts = np.tile([0.0, 0.0, zeta * L_M], (t.size, 1))
    return vol.field(pts, t, TONGUE, OPTICS)[0].astype(float)


def test_puffing_at_the_pool_fire_frequency_with_a_steady_core():
    # Welch spectrum of the flame's presence at the mean flame height on the axis, 8-s
    # Hann segments, averaged over 6 seeds: it peaks at f = 1.5 / sqrt(D) (0.125 Hz bins).
    f_puff = 1.5 / math.sqrt(D_M)
    acc = 0.0
    for seed in range(6):
        vol = ff.FlameVolume(np.random.default_rng(seed), TABLE, LAMBDA)
        tip = _presence_series(vol, 1.0)
        core = _presence_series(vol, 0.3)
        seg = tip.reshape(8, -1)
        seg = seg - seg.mean(axis=1, keepdims=True)
        acc = acc + (np.abs(np.fft.rfft(seg * np.hanning(seg.shape[1]), axis=1)) ** 2).mean(0)
        assert core.std() < 0.25  # the continuous zone barely flickers (measured 0.12-0.18)
        assert tip.std() > 0.45  # the tips are there about half of the time
    freqs = np.fft.rfftfreq(seg.shape[1], 1.0 / 30.0)
    assert freqs[np.argmax(acc[1:]) + 1] == pytest.approx(f_puff, rel=0.15)


def _side_view(vol, time_s, n_u=60, n_v=90):
    cam = np.array([0.0, -12.0, 0.5 * L_M])
    f = 300.0
    u, v = np.meshgrid(np.arange(n_u) - n_u / 2 + 0.5, np.arange(n_v) - n_v / 2 + 0.5)
    d = np.stack([u / f * 4, np.ones_like(u), -v / f * 4], -1).reshape(-1, 3)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    rad, tr = vol.trace(cam, d, np.full(d.shape[0], np.inf), [TONGUE], OPTICS, time_s)
    return rad.reshape(n_v, n_u, 3), tr.reshape(n_v, n_u, 3)


def test_white_yellow_base_and_red_tips():
    vol = ff.FlameVolume(np.random.default_rng(11), TABLE, LAMBDA)
    frames = [_side_view(vol, t)[0] for t in np.arange(0.0, 4.0, 0.25)]
    rad = np.mean(frames, axis=0)  # (v, u, 3), row 0 at the top
    rows = rad.sum(axis=1)
    lit = rows[:, 0] > 0.01 * rows[:, 0].max()
    top, bottom = np.flatnonzero(lit)[[0, -1]]
    third = (bottom - top) // 3
    upper = rows[top : top + third].sum(axis=0)
    lower = rows[bottom - third : bottom + 1].sum(axis=0)
    # greener (yellower) below: the soot cools by 8 % per flame height (measured ratio 1.11)
    assert lower[1] / lower[0] > 1.05 * upper[1] / upper[0]
    assert lower[0] > upper[0]  # and brighter


def test_trace_is_physical():
    vol = ff.FlameVolume(np.random.default_rng(2), TABLE, LAMBDA)
    rad, tr = _side_view(vol, 1.0)
    assert np.all(rad >= 0) and np.all((tr >= 0) & (tr <= 1))
    assert np.all(tr[:3] == 1) and np.all(rad[:3] == 0)  # rays above the volume
    # an opaque surface in front of the flame hides it
    cam = np.array([0.0, -12.0, 0.5 * L_M])
    d = np.array([[0.0, 1.0, 0.0]])
    rad_hidden, tr_hidden = vol.trace(cam, d, np.array([5.0]), [TONGUE], OPTICS, 1.0)
    assert np.all(rad_hidden == 0) and np.all(tr_hidden == 1)


def test_integrator_matches_the_analytic_slab(monkeypatch):
    # With flame present at one temperature wherever the envelope is, a ray crossing a path s
    # of it receives B_c(T) (1 - exp(-kappa_c s)) and passes exp(-kappa_c s) of the light
    # behind. The march takes 16 equal steps across the tongue's box (depth 2 r along y) and
    # counts the steps whose midpoints lie within the envelope's chord at the ray's height.
    vol = ff.FlameVolume(np.random.default_rng(2), TABLE, LAMBDA, samples=16)

    def uniform(points, time_s, base, radius, height_m, lean, optics):
        shape = np.asarray(points).shape[:-1]
        return np.ones(shape, dtype=bool), np.full(shape, 1500.0)

    monkeypatch.setattr(vol, "_field_at", uniform)
    z = 1.0
    cam = np.array([0.0, -10.0, z])
    d = np.array([[0.0, 1.0, 0.0]])
    rad, tr = vol.trace(cam, d, np.array([np.inf]), [TONGUE], OPTICS, 0.0)
    r = TONGUE.radius_m
    env = r * math.sqrt(1.0 - (z / L_M) / (1.0 + 3.5 * 0.35))
    ds = 2 * r / 16
    mids = -r + (np.arange(16) + 0.5) * ds
    s = np.count_nonzero(np.abs(mids) <= env) * ds
    assert 0.8 * 2 * r < s < 2 * r
    kappa = 0.8 * 600.0 / LAMBDA
    assert tr[0] == pytest.approx(np.exp(-kappa * s), rel=1e-5)
    assert rad[0] == pytest.approx(TABLE.raw(1500.0) * (1 - np.exp(-kappa * s)), rel=1e-5)


def test_spectral_soot_absorption_has_the_given_planck_mean():
    # Reference: the Planck mean of kappa = a / lambda integrated numerically,
    # int kappa B dlambda / int B dlambda, must give back the total coefficient.
    from scenes.flame_field import spectral_soot_absorption

    c1, c2 = 1.191042e-16, 1.438777e-2  # 2 h c^2 (W m^2 / sr), h c / k (m K)
    t = 1373.15
    lam = np.geomspace(50e-9, 2e-3, 400_000)
    planck = c1 / lam**5 / np.expm1(c2 / (lam * t))
    kappa_600 = spectral_soot_absorption(0.8, t, 600.0)
    a = kappa_600 * 600e-9
    mean = np.trapezoid(a / lam * planck, lam) / np.trapezoid(planck, lam)
    assert mean == pytest.approx(0.8, rel=2e-3)
    assert kappa_600 == pytest.approx(0.8 * 4.56, rel=0.01)  # visible soot is far more opaque
    with pytest.raises(ValueError, match="soot absorption"):
        spectral_soot_absorption(0.8, -1.0, 600.0)
