"""Terrain: DEM sources, loaders and the MuJoCo heightfield that must match the DEM."""

import cv2
import mujoco
import numpy as np
import pytest

from scenes.terrain import (
    Terrain,
    TerrainError,
    add_heightfield,
    fractal_terrain,
    jacksboro_terrain,
    load_dem,
)


def _ray_heights(terrain: Terrain, xy: np.ndarray) -> np.ndarray:
    spec = mujoco.MjSpec()
    add_heightfield(spec, terrain)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    top = float(terrain.elevation_m.max()) + 50.0
    gid = np.zeros(1, np.int32)
    out = []
    for x, y in xy:
        d = mujoco.mj_ray(
            model, data, np.array([x, y, top]), np.array([0.0, 0.0, -1.0]), None, 1, -1, gid, None
        )
        assert d >= 0.0, (x, y)
        out.append(top - d)
    return np.array(out)


def test_fractal_is_seeded_spans_its_relief_and_roughness_adds_detail():
    a = fractal_terrain((64, 80), 2.0, 35.0, 0.5, np.random.default_rng(3))
    b = fractal_terrain((64, 80), 2.0, 35.0, 0.5, np.random.default_rng(3))
    c = fractal_terrain((64, 80), 2.0, 35.0, 0.5, np.random.default_rng(4))
    assert np.array_equal(a.elevation_m, b.elevation_m) and not np.array_equal(
        a.elevation_m, c.elevation_m
    )
    assert a.elevation_m.min() == pytest.approx(0.0) and a.elevation_m.max() == pytest.approx(35.0)
    smooth = fractal_terrain((128, 128), 1.0, 10.0, 0.05, np.random.default_rng(5))
    rugged = fractal_terrain((128, 128), 1.0, 10.0, 0.9, np.random.default_rng(5))
    lap = lambda t: float(np.mean(np.abs(cv2.Laplacian(t.elevation_m, cv2.CV_64F))))  # noqa: E731
    assert lap(rugged) > 3.0 * lap(smooth)
    with pytest.raises(TerrainError, match="roughness"):
        fractal_terrain((8, 8), 1.0, 5.0, 1.0, np.random.default_rng(0))


@pytest.mark.parametrize("origin", [(0.0, 0.0), (-130.0, 250.0)])
def test_heightfield_matches_the_dem(origin):
    """At samples: within 1e-4 of the relief (float32 storage); between: the triangulation bound."""
    terrain = fractal_terrain((41, 53), 2.5, 30.0, 0.6, np.random.default_rng(1), origin)
    rng = np.random.default_rng(2)
    ny, nx = terrain.shape
    r, c = rng.integers(0, ny, 60), rng.integers(0, nx, 60)
    c = np.clip(c, 1, nx - 2)  # keep rays off the outer boundary
    r = np.clip(r, 1, ny - 2)
    xy = np.column_stack([origin[0] + (c + 0.5) * 2.5, origin[1] + (r + 0.5) * 2.5])
    np.testing.assert_allclose(
        _ray_heights(terrain, xy), terrain.elevation_m[r, c], atol=30.0 * 1e-4 + 1e-6
    )
    x0, x1, y0, y1 = terrain.extent_m
    pts = np.column_stack([rng.uniform(x0 + 3, x1 - 3, 200), rng.uniform(y0 + 3, y1 - 3, 200)])
    err = np.abs(_ray_heights(terrain, pts) - terrain.elevation_at(pts))
    assert err.max() <= terrain.triangulation_error_bound_m() + 1e-3


def test_flat_terrain_compiles():
    t = Terrain(np.full((5, 6), 12.0), 10.0)
    h = _ray_heights(t, np.array([[25.0, 25.0]]))
    assert h[0] == pytest.approx(12.0, abs=2e-3)


def test_loaders_round_trip(tmp_path):
    z = fractal_terrain((20, 30), 5.0, 80.0, 0.4, np.random.default_rng(0)).elevation_m + 100.0
    np.save(tmp_path / "a.npy", z)
    assert np.array_equal(load_dem(tmp_path / "a.npy", resolution_m=5.0).elevation_m, z)
    np.savez(tmp_path / "b.npz", elevation_m=z, resolution_m=5.0)
    t = load_dem(tmp_path / "b.npz", origin_m=(10.0, 20.0))
    assert t.resolution_m == 5.0 and t.origin_m == (10.0, 20.0) and np.array_equal(t.elevation_m, z)
    units = np.round(z / 0.1).astype(np.uint16)
    cv2.imwrite(str(tmp_path / "c.png"), units[::-1])  # image row 0 = north
    t = load_dem(tmp_path / "c.png", resolution_m=5.0)
    np.testing.assert_allclose(t.elevation_m, z, atol=0.05 + 1e-9)


@pytest.mark.parametrize(
    ("name", "content", "kwargs", "match"),
    [
        ("missing.npy", None, {"resolution_m": 1.0}, "no such DEM file"),
        ("x.xyz", b"1 2 3", {}, "unsupported DEM format"),
        ("bad.npy", b"garbage", {"resolution_m": 1.0}, "cannot read"),
        ("nores.npy", np.zeros((4, 4)), {}, "resolution_m"),
        ("nan.npy", np.array([[0.0, np.nan], [1.0, 2.0]]), {"resolution_m": 1.0}, "non-finite"),
        ("eight.png", np.zeros((4, 4), np.uint8), {"resolution_m": 1.0}, "16-bit"),
    ],
)
def test_bad_dem_files_name_the_file(tmp_path, name, content, kwargs, match):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif isinstance(content, np.ndarray):
        if name.endswith(".png"):
            cv2.imwrite(str(path), content)
        else:
            np.save(path, content)
    with pytest.raises(TerrainError, match=match) as exc:
        load_dem(path, **kwargs)
    assert name in str(exc.value)


def test_geotiff_without_rasterio_names_the_extra(tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_rasterio(name, *args, **kwargs):
        if name == "rasterio":
            raise ImportError("no rasterio")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_rasterio)
    (tmp_path / "d.tif").write_bytes(b"II*\x00")
    with pytest.raises(TerrainError, match=r"firebench\[geotiff\]"):
        load_dem(tmp_path / "d.tif")


def test_jacksboro_is_real_terrain():
    t = jacksboro_terrain()
    assert 70.0 < t.resolution_m < 80.0
    ny, nx = t.shape
    assert 400 < ny < 460 and 380 < nx < 420  # ~32 km x ~30 km
    assert t.elevation_m.min() >= 236.0 - 1e-9 and t.elevation_m.max() <= 1076.0 + 1e-9
    assert t.elevation_m.max() - t.elevation_m.min() > 600.0
