"""firebench.sensors: synthetic visual, IR and UV sensors, segmentation and calibration.

Consumes ``scenes`` (rendered frames, ray casts, ground truth); produces what ``fusion`` takes:
binary images and fire-sensor decisions. Everything after the pixels is a pure function on
arrays; the classes hold a model, its intrinsics and its own random stream.

* :mod:`sensors.visual`: EMVA 1288 camera chain on MuJoCo's RGB render or the HDR radiance
  pass of :mod:`scenes.radiance` (auto-exposure, glare, motion blur: :mod:`sensors.exposure`).
* :mod:`sensors.infrared`: radiometric LWIR microbolometer (Planck band radiance, NETD, fixed
  pattern, fixed 14-bit calibration, super-sampled sub-pixel flames).
* :mod:`sensors.uv`: ray-cast UVTRON-type detector (counts, dead time, gate decision).
* :mod:`sensors.pyrender_backend`: a second renderer (pyrender) of the same world.
* :mod:`sensors.segmentation`: IR thresholds (trained, Otsu), fire-colour rules and flicker.
* :mod:`sensors.calibration`: measured P_D / P_F with intervals, ``calibration.json``.
* :mod:`sensors.chains`: one interface for both cameras (world passes in; image, truth, depth
  and pose out).
* :mod:`sensors.truth`: the ground-truth rules of "fire in view" behind every P_D / P_F.
"""

from sensors.calibration import (
    Calibration,
    OutcomeTally,
    SensorCalibration,
    load_calibration,
    save_calibration,
    wilson_interval,
)
from sensors.chains import CameraChain, CameraFrame, InfraredChain, VisualChain, make_camera_chain
from sensors.errors import SensorError
from sensors.infrared import (
    InfraredCamera,
    InfraredCameraModel,
    IrImage,
    planck_band_radiance_w_m2_sr,
    supersampled_intrinsics,
)
from sensors.segmentation import (
    FlickerBuffer,
    fire_colour_mask,
    ir_frame_score,
    otsu_threshold,
    segment_ir,
    segment_visual,
    select_ir_frame_threshold,
    select_ir_threshold,
)
from sensors.uv import UVDetector, UVDetectorModel, UVReading
from sensors.visual import DEFAULT_VISUAL, VisualCamera, VisualCameraModel

__all__ = [
    "DEFAULT_VISUAL",
    "Calibration",
    "CameraChain",
    "CameraFrame",
    "FlickerBuffer",
    "InfraredCamera",
    "InfraredCameraModel",
    "InfraredChain",
    "IrImage",
    "OutcomeTally",
    "SensorCalibration",
    "SensorError",
    "UVDetector",
    "UVDetectorModel",
    "UVReading",
    "VisualCamera",
    "VisualCameraModel",
    "VisualChain",
    "fire_colour_mask",
    "ir_frame_score",
    "load_calibration",
    "make_camera_chain",
    "otsu_threshold",
    "planck_band_radiance_w_m2_sr",
    "save_calibration",
    "segment_ir",
    "segment_visual",
    "select_ir_frame_threshold",
    "select_ir_threshold",
    "supersampled_intrinsics",
    "wilson_interval",
]
