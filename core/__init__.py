"""The leaf package: data types, errors, config models, the cell layout and transforms that every
other package shares. It imports nothing else of pickcell (tests/test_import_rules.py)."""

from core.errors import CellError, ConfigError, DriverError, DriverTimeout
from core.execution import ExecutionOutcome, ExecutionResult, GripResult
from core.failures import FailureKind
from core.frames import CameraIntrinsics, FloatArray, RGBDFrame
from core.joints import JointLimits, JointState, JointTrajectory
from core.layout import BinParams, BoxParams, CellLayout
from core.params import StrictParams, join_key, validate_params
from core.robot import ArmModel
from core.steps import PHASE_OF_STEP, Phase, StepName
from core.transforms import R_from_rpy, T_from_xyz_rpy, quat_xyzw_from_R, transform_points

__all__ = [
    "PHASE_OF_STEP",
    "ArmModel",
    "BinParams",
    "BoxParams",
    "CameraIntrinsics",
    "CellError",
    "CellLayout",
    "ConfigError",
    "DriverError",
    "DriverTimeout",
    "ExecutionOutcome",
    "ExecutionResult",
    "FailureKind",
    "FloatArray",
    "GripResult",
    "JointLimits",
    "JointState",
    "JointTrajectory",
    "Phase",
    "RGBDFrame",
    "R_from_rpy",
    "StepName",
    "StrictParams",
    "T_from_xyz_rpy",
    "join_key",
    "quat_xyzw_from_R",
    "transform_points",
    "validate_params",
]
