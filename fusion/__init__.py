"""firebench.fusion: the grid-based Bayesian fuser of Merino, Caballero and Ollero (2006).

Pure maths on arrays (NumPy and OpenCV's array routines): no rendering, and no imports from
``scenes``, ``sensors`` or ``scenarios``. Equation numbers in comments refer to the paper.
"""

from fusion.alarms import (
    Alarm,
    AlarmConfig,
    AlarmRegion,
    AlarmStatus,
    AlarmTracker,
    extract_alarms,
)
from fusion.camera import (
    IR_CAMERA,
    VISUAL_CAMERA,
    CameraReading,
    CameraSensorModel,
    PinholeCamera,
    camera_increment,
    camera_log_ratio,
    evidence_weight,
    project_points,
    unscented_pixel_gaussians,
)
from fusion.errors import FusionInputError, GridFileError
from fusion.fire_sensor import (
    FireSensorModel,
    FireSensorReading,
    fire_sensor_increment,
    fire_sensor_log_ratio,
)
from fusion.geometry import Pose, look_at, rotation_from_euler_zyx, sample_poses, so3_exp
from fusion.grid import FireGrid, GridConfig, GridGeometry, sample_elevation
from fusion.image_expectation import GaussianImageExpectation
from fusion.logodds import LogOddsIncrement, logit, sigmoid
from fusion.occlusion import terrain_visibility
from fusion.transition import SpreadModel, neighbour_rates, predict
from fusion.unscented import sigma_points, unscented_transform

__all__ = [
    "IR_CAMERA",
    "VISUAL_CAMERA",
    "Alarm",
    "AlarmConfig",
    "AlarmRegion",
    "AlarmStatus",
    "AlarmTracker",
    "CameraReading",
    "CameraSensorModel",
    "FireGrid",
    "FireSensorModel",
    "FireSensorReading",
    "FusionInputError",
    "GaussianImageExpectation",
    "GridConfig",
    "GridFileError",
    "GridGeometry",
    "LogOddsIncrement",
    "PinholeCamera",
    "Pose",
    "SpreadModel",
    "camera_increment",
    "camera_log_ratio",
    "evidence_weight",
    "extract_alarms",
    "fire_sensor_increment",
    "fire_sensor_log_ratio",
    "logit",
    "look_at",
    "neighbour_rates",
    "predict",
    "project_points",
    "rotation_from_euler_zyx",
    "sample_elevation",
    "sample_poses",
    "sigma_points",
    "sigmoid",
    "so3_exp",
    "terrain_visibility",
    "unscented_pixel_gaussians",
    "unscented_transform",
]
