"""Bring your own algorithm: the segmenter and fuser protocols, and the bundled implementations.

The bench exists to test algorithms other than ours. A scenario (``fuser.segmenter``,
``fuser.fuser``) or the command line (``--segmenter``, ``--fuser``) names an implementation by
import path, ``package.module:Name``; :func:`load_plugin` imports it and checks that it has the
protocol's methods. The mission (:mod:`scenarios.mission`) talks to both only through these
protocols, and the bundled :class:`ThresholdSegmenter` and :class:`GridFuser` implement them
the same way a user's class would.

**Segmenter** (constructed as ``Name(ir_threshold_counts=...)``, the calibration's trained IR
threshold or None, plus ``visual_rule=..., visual_colour_params=...`` when the calibration
trained the visual rule's operating point; it should accept and may ignore other keywords):

* ``segment_ir(counts) -> mask``: (H, W) uint16 14-bit IR counts to an (H, W) bool fire mask;
* ``segment_visual(rgb) -> mask``: (H, W, 3) uint8 sRGB to an (H, W) bool mask. It is called
  on consecutive frames of one camera and may keep state (flicker); ``reset()`` is called when
  the camera starts viewing a new alarm;
* optionally ``visual_warm_up_frames`` (int, default 0): how many visual frames after a
  ``reset()`` the segmenter needs before its masks mean anything (a flicker history). Their
  masks are not sent to the fuser, which would read an empty warm-up mask as "no fire in
  view", and ``firebench realcheck`` does not score them;
* optionally ``segment_still(rgb) -> mask``: one photograph with no history, for
  ``firebench realcheck``'s still images (without it they are not scored).

**Fuser** (constructed as ``Name(geometry=GridGeometry, spec=FuserSpec, models=dict,
rng=numpy.random.Generator)``, with ``models`` the fuser's sensor models ``{"uv", "ir",
"visual"}`` and ``rng`` its own seeded stream, e.g. for eq. (7)'s pose samples):

* ``apply(reading)``: a :class:`fusion.FireSensorReading` or :class:`fusion.CameraReading`,
  delivered in time-stamp order;
* ``advance_to(time_s)``: the clock moves on (prediction, and the alarm evaluation every
  ``spec.alarm_period_s``);
* ``alarms() -> dict[int, fusion.Alarm]``: every alarm ever raised, by id, with ``status``
  (``.value`` ``raised``, ``confirmed`` or ``discarded``), ``raised_s``, ``region`` (its
  ``mean_m``, ``covariance_m2`` and ``cells``) and ``history`` of ``(time_s, mean_m,
  covariance_m2, mass, peak)``;
* ``probability() -> ndarray``: (ny, nx) per-cell fire probability on ``geometry``;
* optionally ``finish(time_s)``: called once at the end of the mission (the bundled fuser
  evaluates its alarms one last time).
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
from typing import Any, Protocol, runtime_checkable

import numpy as np

from fusion import (
    AlarmConfig,
    AlarmTracker,
    CameraReading,
    FireGrid,
    GridConfig,
    GridGeometry,
    SpreadModel,
    terrain_visibility,
)
from sensors.segmentation import FlickerBuffer, segment_ir, segment_visual

# cells farther than this from a camera are not tested for occlusion (left visible): the
# confirmer's views reach ~60 m; a 250 m radius costs ~10-30 ms a frame on a 1 m grid
_OCCLUSION_RADIUS_M = 250.0


class PluginError(ValueError):
    """A plugin path that does not import, or a class without the protocol's methods."""


@runtime_checkable
class Segmenter(Protocol):
    """What the mission asks of a segmenter (module docstring)."""

    def segment_ir(self, counts: np.ndarray) -> np.ndarray: ...  # noqa: D102

    def segment_visual(self, rgb: np.ndarray) -> np.ndarray: ...  # noqa: D102

    def reset(self) -> None: ...  # noqa: D102


@runtime_checkable
class Fuser(Protocol):
    """What the mission asks of a fuser (module docstring)."""

    def apply(self, reading: Any) -> None: ...  # noqa: D102

    def advance_to(self, time_s: float) -> None: ...  # noqa: D102

    def alarms(self) -> dict: ...  # noqa: D102

    def probability(self) -> np.ndarray: ...  # noqa: D102


class ThresholdSegmenter:
    """firebench's segmentation (:mod:`sensors.segmentation`) behind the protocol.

    IR: the trained count threshold (the calibration's ``ir_threshold_counts``), Otsu's
    fallback when None. Visual: the fire-colour rule (the calibration's ``visual_rule`` and
    its trained ``visual_colour_params`` when it has them) with the Phillips-style flicker
    buffer.
    """

    def __init__(
        self,
        ir_threshold_counts: int | None = None,
        visual_rule: str = "chen",
        flicker_frames: int = 10,
        visual_colour_params: dict | None = None,
        **_: Any,
    ) -> None:
        """Keep the threshold and the visual rule; the flicker buffer starts empty."""
        self.ir_threshold_counts = ir_threshold_counts
        self.visual_rule = visual_rule
        self.visual_colour_params = dict(visual_colour_params or {})
        self.flicker_frames = flicker_frames
        self._buffer = FlickerBuffer(flicker_frames)

    @property
    def visual_warm_up_frames(self) -> int:
        """Frames after a reset before the flicker window is full (masks empty until then)."""
        return self.flicker_frames - 1

    def segment_ir(self, counts: np.ndarray) -> np.ndarray:
        """Threshold and clean-up (:func:`sensors.segmentation.segment_ir`)."""
        return segment_ir(counts, self.ir_threshold_counts)

    def segment_visual(self, rgb: np.ndarray) -> np.ndarray:
        """Colour and flicker (:func:`sensors.segmentation.segment_visual`)."""
        return segment_visual(
            rgb, self._buffer, rule=self.visual_rule, colour_params=self.visual_colour_params
        )

    def segment_still(self, rgb: np.ndarray) -> np.ndarray:
        """A photograph with no history: the colour rule and the clean-up, no flicker test."""
        return segment_visual(
            rgb,
            None,
            rule=self.visual_rule,
            require_flicker=False,
            colour_params=self.visual_colour_params,
        )

    def reset(self) -> None:
        """A new view: empty the flicker buffer."""
        self._buffer = FlickerBuffer(self.flicker_frames)


class GridFuser:
    """The paper's grid (:class:`fusion.FireGrid`) and alarm tracker behind the protocol."""

    def __init__(
        self,
        geometry: GridGeometry,
        spec: Any,
        models: dict,
        rng: np.random.Generator | None = None,
        **_: Any,
    ) -> None:
        """A grid at the spec's prior, with its transition model and alarm tracker."""
        self.rng = rng if rng is not None else np.random.default_rng(0)
        spread = (
            None
            if spec.spread is None
            else SpreadModel(rate_of_spread_mps=spec.spread.rate_of_spread_m_s)
        )
        self.grid = FireGrid(geometry, GridConfig(prior=spec.prior), spread)
        self.tracker = AlarmTracker(
            AlarmConfig(
                threshold=spec.alarm_threshold,
                period_s=spec.alarm_period_s,
                confirm_probability=spec.confirm_probability,
                confirm_evaluations=spec.confirm_evaluations,
                gate_m=spec.gate_m,
            )
        )
        self.occlusion = bool(getattr(spec, "terrain_occlusion", True))

    def apply(self, reading: Any) -> None:
        """Bayes' update of the grid with one reading (eqs. 1-4).

        A camera reading without its own visibility mask or depth gets one from the grid's
        DEM (:func:`fusion.terrain_visibility` from its pose estimate) when the spec's
        ``terrain_occlusion`` is on: cells behind a ridge are not updated.
        """
        if reading.time_s < self.grid.time_s:  # late but within the network's window
            reading = _retimed(reading, self.grid.time_s)
        if (
            self.occlusion
            and isinstance(reading, CameraReading)
            and reading.visibility is None
            and reading.depth_m is None
        ):
            vis = terrain_visibility(
                self.grid.geometry,
                reading.pose.position_m,
                radius_m=min(reading.model.range_m, _OCCLUSION_RADIUS_M),
            )
            reading = dataclasses.replace(reading, visibility=vis)
        self.grid.apply(reading, self.rng)

    def advance_to(self, time_s: float) -> None:
        """Predict to ``time_s`` (eq. 5) and evaluate the alarms when due (section 3.4)."""
        if time_s > self.grid.time_s:
            self.grid.predict_to(time_s)
        self.tracker.update(self.grid)

    def finish(self, time_s: float) -> None:
        """The end of the mission: one last alarm evaluation, due or not."""
        self.advance_to(time_s)
        self.tracker.update(self.grid, force=True)

    def alarms(self) -> dict:
        """The tracker's alarms by id."""
        return self.tracker.alarms

    def probability(self) -> np.ndarray:
        """The grid's per-cell probability."""
        return self.grid.probability()


_METHODS = {
    Segmenter: ("segment_ir", "segment_visual", "reset"),
    Fuser: ("apply", "advance_to", "alarms", "probability"),
}


def _retimed(reading: Any, time_s: float) -> Any:
    """A reading stamped at ``time_s`` (a message that arrived after the grid moved on)."""
    return dataclasses.replace(reading, time_s=time_s)


_INIT_KEYWORDS = {
    Segmenter: ("ir_threshold_counts",),
    Fuser: ("geometry", "spec", "models", "rng"),
}
"""The keywords the mission constructs each kind of plugin with."""


def load_plugin(path: str, protocol: type) -> type:
    """Import ``package.module:Name`` and check it implements ``protocol``.

    Checked before any work: the path's form (absolute, dotted identifiers), the import
    (a module that raises or does not parse is named with the exception), the class, its
    methods, and that its constructor accepts the keywords the mission passes.

    Raises:
        PluginError: naming the path and what is wrong.
    """
    shown = repr(path) if not isinstance(path, str) or len(path) <= 80 else repr(path[:77] + "...")
    if not isinstance(path, str) or path.count(":") != 1:
        raise PluginError(f"{shown}: need an import path 'package.module:Name'")
    module_name, name = path.split(":")
    parts = module_name.split(".")
    if not module_name or not all(p.isidentifier() for p in parts) or not name.isidentifier():
        raise PluginError(
            f"{shown}: need an absolute import path 'package.module:Name' (dotted Python "
            "names; no relative '.module', no empty part)"
        )
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise PluginError(f"{path}: cannot import {module_name!r}: {exc}") from None
    except SyntaxError as exc:
        raise PluginError(
            f"{path}: {module_name!r} does not parse: {exc.filename}:{exc.lineno}: {exc.msg}"
        ) from None
    except Exception as exc:  # the plugin module's own code raised while importing
        raise PluginError(
            f"{path}: importing {module_name!r} raised {type(exc).__name__}: {str(exc)[:200]}"
        ) from None
    cls = getattr(module, name, None)
    if cls is None:
        raise PluginError(f"{path}: module {module_name!r} has no {name!r}")
    if not isinstance(cls, type):
        raise PluginError(f"{path}: {name} is a {type(cls).__name__}, not a class")
    missing = [m for m in _METHODS[protocol] if not callable(getattr(cls, m, None))]
    if missing:
        raise PluginError(
            f"{path}: {name} does not implement {protocol.__name__}: missing {', '.join(missing)}"
        )
    keywords = _INIT_KEYWORDS[protocol]
    try:
        inspect.signature(cls).bind(**dict.fromkeys(keywords))
    except TypeError as exc:
        raise PluginError(
            f"{path}: {name}'s constructor must accept the keywords {', '.join(keywords)} ({exc})"
        ) from None
    except ValueError:  # no signature to inspect (a builtin): checked when constructed
        pass
    return cls


def construct_plugin(cls: type, path: str | None, **kwargs: Any) -> Any:
    """``cls(**kwargs)``, a plugin constructor that raises named as the plugin's fault."""
    try:
        return cls(**kwargs)
    except Exception as exc:
        if path is None:  # a bundled class: a defect of firebench's, not the user's input
            raise
        raise PluginError(
            f"{path}: constructing {cls.__name__} raised {type(exc).__name__}: {str(exc)[:200]}"
        ) from None
