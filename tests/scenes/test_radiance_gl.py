"""The radiance shader against the numpy reference: the same light, pixel by pixel, on the
sky, sunlit and shaded ground, objects, haze, water, flames and smoke."""

import numpy as np
import pytest

import scenes.radiance as radiance
from scenes import FireConfig, SceneRenderer
from scenes.landcover import LandCover, LandCoverClass
from scenes.radiance import AtmosphereConfig, RadianceRenderer
from sensors.colour import NIKON_D5100

from .test_radiance import _PX, _look, _world


def _compare(world, frames=2, atmosphere=None):
    rr = RadianceRenderer(world, NIKON_D5100, atmosphere, rng=np.random.default_rng(7))
    out = []
    with SceneRenderer(world.model, *_PX) as r:
        for _ in range(frames):
            world.advance_to(world.time_s + 0.3)
            gl = rr.render(r, "heliv", "visual", method="gl")
            ref = rr.render(r, "heliv", "visual", method="numpy")
            out.append((gl, ref))
    rr.close()
    return out


def _assert_close(gl, ref, *, rel=1e-3, share=0.002):
    # float32 arithmetic and the texture units' filtering against numpy's: per pixel within
    # `rel`, except a `share` of pixels where a discrete decision (a flame's presence
    # threshold, a shadow edge) falls the other way
    a, b = gl.radiance, ref.radiance
    err = np.abs(a - b) / (np.abs(b) + 1e-3)
    assert np.all(np.isfinite(a))
    assert np.mean(err.max(axis=-1) > rel) <= share
    assert np.percentile(err, 99) < rel
    assert np.array_equal(gl.geom_id, ref.geom_id)


def test_shader_matches_the_reference_on_ground_sky_and_shadow(gl_backend):
    world = _world()
    _look(world, (100.0, 160.0, 0.0), (100.0, 40.0, 25.0))
    for gl, ref in _compare(world, atmosphere=AtmosphereConfig(visibility_m=300.0)):
        assert (gl.geom_id < 0).any() and (gl.geom_id >= 0).any()  # sky and ground in view
        _assert_close(gl, ref)


def test_shader_matches_the_reference_on_water(gl_backend):
    n = 101
    cover = np.full((n, n), LandCoverClass.GRASS, np.uint8)
    cover[:, 50:] = LandCoverClass.WATER
    world = _world(land_cover=LandCover(cover, 2.0))
    _look(world, (100.0, 100.0, 0.0), (100.0, 40.0, 30.0))
    for gl, ref in _compare(world, frames=1):
        _assert_close(gl, ref)


def test_shader_matches_the_reference_on_flames_and_smoke(gl_backend, monkeypatch):
    monkeypatch.setattr(radiance, "_SMOKE_GRID_PX", 10**6)  # the reference's smoke per pixel
    world = _world(fires=(FireConfig("f", (100.0, 100.0), 2.0),))
    _look(world, (100.0, 100.0, 3.0), (100.0, 78.0, 8.0))
    for gl, ref in _compare(world, frames=3):
        assert ref.fire_truth.sum() > 50
        _assert_close(gl, ref, rel=2e-3, share=0.01)
        assert np.abs(gl.flame_opacity - ref.flame_opacity).mean() < 2e-3
        assert np.mean(gl.fire_truth != ref.fire_truth) < 0.002


def test_shader_limits_are_named(gl_backend):
    fires = tuple(FireConfig(f"f{i}", (20.0 + 9.0 * (i % 18), 20.0 + 40.0 * (i // 18)), 1.0)
                  for i in range(17))  # fmt: skip
    world = _world(fires=fires)
    rr = RadianceRenderer(world, NIKON_D5100, rng=np.random.default_rng(0))
    with SceneRenderer(world.model, *_PX) as r:
        with pytest.raises(ValueError, match="at most 16 fires"):
            rr.render(r, "heliv", "visual")
        assert rr.render(r, "heliv", "visual", method="numpy").radiance.shape == (_PX[1], _PX[0], 3)
    with pytest.raises(ValueError, match="method"):
        RadianceRenderer(world, NIKON_D5100, rng=np.random.default_rng(0), method="cuda")
