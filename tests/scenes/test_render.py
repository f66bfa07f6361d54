"""Offscreen rendering: backend selection, metric depth, segmentation ids, hidden geoms."""

import mujoco
import numpy as np
import pytest

from scenes import render
from scenes.cameras import CameraIntrinsics, add_camera
from scenes.render import SceneRenderer, select_backend


def _box_scene():
    spec = mujoco.MjSpec()
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 160, 120
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[50, 50, 1], rgba=[0.4, 0.5, 0.3, 1]
    )
    spec.worldbody.add_geom(
        name="box", type=mujoco.mjtGeom.mjGEOM_BOX, size=[2, 2, 1], pos=[0, 0, 1], rgba=[1, 0, 0, 1]
    )
    k = CameraIntrinsics.from_hfov(60.0, 160, 120)
    down = np.diag([1.0, -1.0, -1.0])  # image x east, image y south, optical axis down
    add_camera(spec.worldbody, "down", k, pos_m=np.array([0.0, 0.0, 30.0]), rotation_cv=down)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_depth_is_metric_and_segmentation_names_the_geoms(gl_backend):
    model, data = _box_scene()
    with SceneRenderer(model, 160, 120) as r:
        frame = r.render(data, "down", depth=True, segmentation=True)
        box = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "box")
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        assert frame.geom_id[60, 80] == box and frame.geom_id[5, 5] == floor
        # depth along the optical axis: the box top is 28 m away, the floor 30 m
        assert frame.depth_m[60, 80] == pytest.approx(28.0, abs=2e-3)
        assert frame.depth_m[5, 5] == pytest.approx(30.0, abs=2e-3)
        assert frame.rgb[60, 80, 0] > 150 and frame.rgb[60, 80, 1] < 100
        hidden = r.render(data, "down", segmentation=True, hidden_geoms=np.array([box]))
        assert hidden.geom_id[60, 80] == floor
        assert model.geom_rgba[box, 3] == 1.0  # restored after the frame
        # image orientation: north (+y) is at the top of a north-up downward view
        spec_row = np.nonzero(frame.geom_id[:, 80] == box)[0]
        assert abs(spec_row.mean() - 59.5) < 1.0


def test_sky_has_infinite_depth(gl_backend):
    spec = mujoco.MjSpec()
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 64, 48
    spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.4, 0.6, 0.9],
        rgb2=[1, 1, 1],
        width=64,
        height=64,
    )
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[100, 100, 1])
    # optical axis north and level: the upper half of the image is sky
    level = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    k = CameraIntrinsics.from_hfov(60.0, 64, 48)
    add_camera(spec.worldbody, "c", k, pos_m=np.array([0.0, 0.0, 2.0]), rotation_cv=level)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with SceneRenderer(model, 64, 48) as r:
        frame = r.render(data, "c", depth=True, segmentation=True)
    assert np.all(np.isinf(frame.depth_m[frame.geom_id < 0]))
    assert np.all(np.isinf(frame.depth_m[:10]))
    assert np.all(np.isfinite(frame.depth_m[-10:]))


def test_backend_selection_order(monkeypatch):
    monkeypatch.setenv("FIREBENCH_GL", "osmesa")
    assert select_backend() == "osmesa"
    assert select_backend("egl") == "egl"
    monkeypatch.delenv("FIREBENCH_GL")
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    assert select_backend() == "osmesa"
    with pytest.raises(ValueError, match="unknown OpenGL backend 'vulkan'"):
        select_backend("vulkan")


def test_failure_lists_every_backend_and_the_fix(monkeypatch):
    def broken(name):
        raise OSError(f"lib for {name} missing")

    monkeypatch.setattr(render, "_context_class", broken)
    monkeypatch.setattr(render, "_probe_in_subprocess", lambda name: f"{name} probe failed")
    with pytest.raises(render.RenderingUnavailable) as err:
        render.open_gl_context(8, 8, "egl")
    text = str(err.value)
    assert "egl: OSError: lib for egl missing" in text
    assert "osmesa: osmesa probe failed" in text
    assert "apt-get install -y libosmesa6" in text and "libegl1" in text


def test_renderer_rejects_sizes_beyond_the_offscreen_buffer(gl_backend):
    model, _ = _box_scene()
    with pytest.raises(ValueError, match="offscreen buffer"):
        SceneRenderer(model, 640, 480)


_OSMESA_SCRIPT = """
import os, sys
import numpy as np
sys.path.insert(0, {root!r})
from tests.scenes.test_render import _box_scene
from scenes.render import SceneRenderer
model, data = _box_scene()
with SceneRenderer(model, 160, 120, backend="osmesa") as r:
    f = r.render(data, "down", depth=True, segmentation=True)
    assert r.backend == "osmesa"
np.savez({out!r}, rgb=f.rgb, depth=f.depth_m, ids=f.geom_id)
"""


def test_osmesa_renders_the_same_scene_as_egl(gl_backend, tmp_path):
    """OSMesa (software GL) in its own process draws what EGL draws, to the last few bits."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[2])
    out = tmp_path / "osmesa.npz"
    env = {k: v for k, v in os.environ.items() if k not in ("PYOPENGL_PLATFORM", "MUJOCO_GL")}
    env["FIREBENCH_GL"] = "osmesa"
    proc = subprocess.run(
        [sys.executable, "-c", _OSMESA_SCRIPT.format(root=root, out=str(out))],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    other = np.load(out)
    model, data = _box_scene()
    with SceneRenderer(model, 160, 120) as r:
        mine = r.render(data, "down", depth=True, segmentation=True)
    assert np.mean(other["ids"] == mine.geom_id) > 0.995  # edges may rasterise differently
    np.testing.assert_allclose(other["depth"], mine.depth_m, atol=0.01)
    assert np.mean(np.abs(other["rgb"].astype(int) - mine.rgb.astype(int))) < 3.0


def test_one_pass_depth_equals_the_colour_pass_depth(gl_backend):
    # without rgb the depth is read from the segmentation pass: the same geometry, so the same
    # depth bit for bit, and the same ids
    model, data = _box_scene()
    with SceneRenderer(model, 160, 120) as r:
        two = r.render(data, "down", rgb=True, depth=True, segmentation=True)
        one = r.render(data, "down", rgb=False, depth=True, segmentation=True)
    assert one.rgb is None
    assert np.array_equal(one.geom_id, two.geom_id)
    assert np.array_equal(one.depth_m, two.depth_m)
