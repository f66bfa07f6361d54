"""Offscreen rendering: the OpenGL backend, and RGB / depth / segmentation frames of any camera.

Backend selection (:func:`select_backend`), first match wins:

1. the ``backend`` argument (``"egl"`` or ``"osmesa"``);
2. the ``FIREBENCH_GL`` environment variable;
3. ``MUJOCO_GL`` when it names ``egl`` or ``osmesa``;
4. ``egl`` when ``libEGL`` is installed, else ``osmesa`` when ``libOSMesa`` is, else ``egl``.

PyOpenGL binds one platform per process (``PYOPENGL_PLATFORM``, fixed when OpenGL is first
imported), so a process renders through one backend only. When the chosen backend cannot open
a context, :class:`RenderingUnavailable` says which backends were tried and why each failed:
the chosen one in this process, every other one in a short-lived subprocess (a real attempt,
not a guess), and how to install the missing library (``apt-get install libegl1
libgl1-mesa-dri`` for EGL, ``libosmesa6`` for OSMesa).

:class:`SceneRenderer` owns its OpenGL context and MuJoCo's ``MjrContext`` with an explicit
lifetime (a context manager, as ``mujoco.Renderer``); it is built on the same MuJoCo calls but
adds what the sensors need: metric depth, per-pixel geom ids, and geoms hidden per frame (a
vehicle's own body is invisible to its own cameras, see :meth:`SceneRenderer.render`).

Tests that render may skip for lack of OpenGL only when ``FIREBENCH_RENDERING_OPTIONAL=1``
(:func:`rendering_optional`); otherwise a broken renderer fails them.
"""

from __future__ import annotations

import ctypes.util
import importlib
import os
import subprocess
import sys
from dataclasses import dataclass

import mujoco
import numpy as np

BACKENDS = ("egl", "osmesa")
_INSTALL_HINT = {
    "egl": "apt-get install -y libegl1 libgl1 libgl1-mesa-dri",
    "osmesa": "apt-get install -y libosmesa6",
}
_LIBRARY = {"egl": "EGL", "osmesa": "OSMesa"}
_PROBE_TIMEOUT_S = 60.0
_NEAR_CLIP_M = 1.0  # near plane: the 24-bit depth error grows as z^2 / near (1.3 cm at 300 m)
_FAR_CLIP_M = 20_000.0  # far clipping plane: a whole 10 km scene stays in view
_SKY_DEPTH_FRACTION = 0.5  # depths beyond this share of the far plane are the skybox


class RenderingUnavailable(RuntimeError):
    """No OpenGL backend could open an offscreen context; the message says why and the fix."""


def rendering_optional() -> bool:
    """Whether the environment allows rendering tests to skip (``FIREBENCH_RENDERING_OPTIONAL``)."""
    return os.environ.get("FIREBENCH_RENDERING_OPTIONAL", "").strip().lower() in {
        "1",
        "true",
        "yes",
    }


def select_backend(backend: str | None = None) -> str:
    """The backend to use (module docstring for the order); raises ``ValueError`` on a bad name."""
    for source, value in (
        ("backend", backend),
        ("FIREBENCH_GL", os.environ.get("FIREBENCH_GL")),
    ):
        if value:
            name = value.strip().lower()
            if name not in BACKENDS:
                raise ValueError(
                    f"{source}: unknown OpenGL backend {value!r}; use one of {BACKENDS}"
                )
            return name
    mujoco_gl = os.environ.get("MUJOCO_GL", "").strip().lower()
    if mujoco_gl in BACKENDS:
        return mujoco_gl
    for name in BACKENDS:
        if ctypes.util.find_library(_LIBRARY[name]):
            return name
    return "egl"


def _context_class(backend: str) -> type:
    """Import the backend's GL context class (sets ``PYOPENGL_PLATFORM`` if unset)."""
    bound = os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    if bound and bound != backend:
        raise RuntimeError(
            f"PyOpenGL is bound to platform {bound!r} in this process (PYOPENGL_PLATFORM), so "
            f"{backend!r} cannot be used here; set FIREBENCH_GL={bound} or start a new process"
        )
    module = importlib.import_module(f"mujoco.{backend}")
    return module.GLContext


def _probe_in_subprocess(backend: str) -> str | None:
    """Try to open a context in a fresh process; None on success, else the reason."""
    code = (
        "import os\n"
        f"os.environ['MUJOCO_GL'] = os.environ['PYOPENGL_PLATFORM'] = {backend!r}\n"
        f"from mujoco.{backend} import GLContext\n"
        "c = GLContext(8, 8)\nc.make_current()\nc.free()\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("PYOPENGL_PLATFORM", "FIREBENCH_GL")}
    try:
        proc = subprocess.run(
            [sys.executable, "-c", code],
            env=env,
            capture_output=True,
            text=True,
            timeout=_PROBE_TIMEOUT_S,
            check=False,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"probe process failed: {exc}"
    if proc.returncode == 0:
        return None
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit status {proc.returncode}"


def open_gl_context(width: int, height: int, backend: str | None = None):
    """Open an offscreen OpenGL context and make it current.

    Returns:
        ``(context, backend_name)``; the context has ``make_current()`` and ``free()``.

    Raises:
        RenderingUnavailable: no backend works; the message lists each one tried and why.
    """
    chosen = select_backend(backend)
    try:
        context = _context_class(chosen)(width, height)
        context.make_current()
        return context, chosen
    except Exception as exc:  # any failure of the GL stack becomes one clear error below
        reasons = {chosen: f"{type(exc).__name__}: {exc}"}
    for other in BACKENDS:
        if other != chosen:
            reason = _probe_in_subprocess(other)
            reasons[other] = (
                reason
                if reason is not None
                else f"works in a fresh process: set FIREBENCH_GL={other} (or MUJOCO_GL={other})"
            )
    lines = [f"offscreen OpenGL rendering is unavailable (chose {chosen!r}); tried:"]
    for name, reason in reasons.items():
        library = ctypes.util.find_library(_LIBRARY[name])
        found = f"lib{_LIBRARY[name]} found" if library else f"lib{_LIBRARY[name]} not found"
        lines.append(f"  {name}: {reason} [{found}; install: {_INSTALL_HINT[name]}]")
    raise RenderingUnavailable("\n".join(lines))


@dataclass(frozen=True)
class Frame:
    """One rendered view.

    Attributes:
        rgb: (H, W, 3) uint8 sRGB, row 0 at the top of the image, or None.
        depth_m: (H, W) float32 distance along the optical axis (metres; ``inf`` where no
            geometry), or None.
        geom_id: (H, W) int32 MuJoCo geom id seen by each pixel (-1: background), or None.
    """

    rgb: np.ndarray | None
    depth_m: np.ndarray | None
    geom_id: np.ndarray | None


class SceneRenderer:
    """Offscreen renderer of a compiled model (a context manager).

    Args:
        model: the compiled model. Its offscreen buffer must be at least ``width`` x ``height``
            (``spec.visual.global_.offwidth / offheight``).
        width: image width, pixels.
        height: image height, pixels.
        backend: ``"egl"``, ``"osmesa"`` or None (:func:`select_backend`).
        max_geom: capacity of the visual scene, geoms.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        width: int,
        height: int,
        *,
        backend: str | None = None,
        max_geom: int = 20_000,
    ) -> None:
        self._gl = None
        self._mjr = None
        if not (isinstance(width, int) and isinstance(height, int) and width > 0 and height > 0):
            raise ValueError(f"renderer size: need positive integers, got {width!r} x {height!r}")
        buf_w, buf_h = model.vis.global_.offwidth, model.vis.global_.offheight
        if width > buf_w or height > buf_h:
            raise ValueError(
                f"renderer size {width}x{height} exceeds the model's offscreen buffer "
                f"{buf_w}x{buf_h} (spec.visual.global_.offwidth / offheight)"
            )
        self.model = model
        self.width, self.height = width, height
        self._gl, self.backend = open_gl_context(width, height, backend)
        self._scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self._option = mujoco.MjvOption()
        self._option.geomgroup[3] = 1  # smoke (scenes.fire.SMOKE_GROUP) is visible
        self._rect = mujoco.MjrRect(0, 0, width, height)
        # Clip planes in metres, independent of the model's extent (MuJoCo scales by it).
        extent = float(model.stat.extent)
        model.vis.map.znear = _NEAR_CLIP_M / extent
        model.vis.map.zfar = _FAR_CLIP_M / extent
        self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._mjr)
        self._mjr.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._rgb = np.empty((height, width, 3), np.uint8)
        self._depth = np.empty((height, width), np.float32)

    @property
    def option(self) -> mujoco.MjvOption:
        """The visualisation options (geom groups, flags) used for every frame."""
        return self._option

    def render(
        self,
        data: mujoco.MjData,
        camera: str | int,
        *,
        rgb: bool = True,
        depth: bool = False,
        segmentation: bool = False,
        hidden_geoms: np.ndarray | None = None,
        segmentation_hidden_geoms: np.ndarray | None = None,
    ) -> Frame:
        """Render the current state of ``data`` from a model camera.

        Args:
            data: the simulation state (kinematics must be current: ``mj_forward`` or a step).
            camera: camera name or id.
            rgb: return the colour image.
            depth: return metric depth along the optical axis.
            segmentation: return the geom id of every pixel (a flat-shaded pass). With
                ``rgb=False`` and no ``segmentation_hidden_geoms`` the depth is read from this
                pass, and the frame costs one render.
            hidden_geoms: (K,) geom ids left out of this frame (e.g. the vehicle's own body);
                they are hidden by a zero geom alpha for the duration of the call.
            segmentation_hidden_geoms: (K,) geom ids left out of the segmentation pass only
                (e.g. translucent smoke, so that pixels name the object behind it).

        Raises:
            ValueError: unknown camera.
            RuntimeError: the renderer was closed.
        """
        if self._mjr is None:
            raise RuntimeError("SceneRenderer.render: the renderer is closed")
        cam_id = (
            mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
            if isinstance(camera, str)
            else int(camera)
        )
        if not (0 <= cam_id < self.model.ncam):
            raise ValueError(f"render.camera: no camera {camera!r} in the model")
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        cam.fixedcamid = cam_id
        self._gl.make_current()
        self._update_scene(data, cam, hidden_geoms)
        out_rgb = out_depth = out_seg = None
        depth_in_seg = (
            depth and segmentation and not rgb and not (
                segmentation_hidden_geoms is not None and len(segmentation_hidden_geoms)
            )
        )  # fmt: skip
        if rgb or (depth and not depth_in_seg):
            mujoco.mjr_render(self._rect, self._scene, self._mjr)
            mujoco.mjr_readPixels(
                self._rgb if rgb else None, self._depth if depth else None, self._rect, self._mjr
            )
            if rgb:
                out_rgb = np.flipud(self._rgb).copy()  # OpenGL rows run bottom-up
            if depth:
                out_depth = self._metric_depth(np.flipud(self._depth))
        if segmentation:
            if segmentation_hidden_geoms is not None and len(segmentation_hidden_geoms):
                extra = np.asarray(segmentation_hidden_geoms, dtype=np.intp)
                both = (
                    extra
                    if hidden_geoms is None
                    else np.concatenate([np.asarray(hidden_geoms, dtype=np.intp), extra])
                )
                self._update_scene(data, cam, both)
            out_seg = self._segmentation(read_depth=depth_in_seg)
            if depth_in_seg:
                out_depth = self._metric_depth(np.flipud(self._depth))
        if out_depth is not None:
            # The skybox writes depth (at ~0.6 of the far plane); no scene reaches that far.
            out_depth[out_depth >= _SKY_DEPTH_FRACTION * _FAR_CLIP_M] = np.inf
        return Frame(out_rgb, out_depth, out_seg)

    def _update_scene(self, data: mujoco.MjData, cam: mujoco.MjvCamera, hidden) -> None:
        """Build the visual scene with ``hidden`` geoms left out (zero alpha, then restored)."""
        ids = None
        if hidden is not None and len(hidden):
            ids = np.asarray(hidden, dtype=np.intp)
            alpha = self.model.geom_rgba[ids, 3].copy()
            self.model.geom_rgba[ids, 3] = 0.0  # MuJoCo leaves zero-alpha geoms out of a scene
        try:
            mujoco.mjv_updateScene(
                self.model, data, self._option, None, cam, mujoco.mjtCatBit.mjCAT_ALL, self._scene
            )
        finally:
            if ids is not None:
                self.model.geom_rgba[ids, 3] = alpha

    def _metric_depth(self, zbuf: np.ndarray) -> np.ndarray:
        """Reversed-Z depth buffer (mjDEPTH_ZEROFAR) -> metres along the optical axis."""
        extent = float(self.model.stat.extent)
        near = np.float64(np.float32(self.model.vis.map.znear * extent))
        far = np.float64(np.float32(self.model.vis.map.zfar * extent))
        # Reversed Z maps eye depth z to d = near (far - z) / (z (far - near)) on [0, 1] (0 = far).
        z = zbuf.astype(np.float64)
        with np.errstate(divide="ignore"):
            metres = near * far / (z * (far - near) + near)
        metres[z <= 0.0] = np.inf
        return metres.astype(np.float32)

    def _segmentation(self, *, read_depth: bool = False) -> np.ndarray:
        """A pass with ids as flat colours: (H, W) int32 geom ids, -1 for background.

        With ``read_depth`` the pass's depth buffer is read into ``self._depth`` too.
        """
        flags = self._scene.flags
        saved = flags.copy()
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        try:
            mujoco.mjr_render(self._rect, self._scene, self._mjr)
            mujoco.mjr_readPixels(
                self._rgb, self._depth if read_depth else None, self._rect, self._mjr
            )
        finally:
            np.copyto(flags, saved)
        code = np.flipud(self._rgb).astype(np.int32)
        segid = code[..., 0] + (code[..., 1] << 8) + (code[..., 2] << 16)  # 0 = background
        n = self._scene.ngeom
        lut = np.full(n + 1, -1, np.int32)
        geom_type = int(mujoco.mjtObj.mjOBJ_GEOM)
        for i in range(n):
            g = self._scene.geoms[i]
            if g.segid >= 0 and g.objtype == geom_type:
                lut[g.segid + 1] = g.objid
        segid[segid > n] = 0  # not a geom of this scene (never expected): background
        return lut[segid]

    def close(self) -> None:
        """Free the MuJoCo and OpenGL contexts (MuJoCo's first, with the GL context current)."""
        if self._mjr is not None:
            self._gl.make_current()
            self._mjr.free()
            self._mjr = None
        if self._gl is not None:
            self._gl.free()
            self._gl = None

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: the GL library may already be gone
            pass
