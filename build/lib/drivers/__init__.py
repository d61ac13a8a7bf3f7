"""Hardware behind interfaces: cameras, arms, grippers, and the registry that builds them."""

from drivers.base import (
    Arm,
    ArmModel,
    Camera,
    CameraIntrinsics,
    Driver,
    ExecutionOutcome,
    ExecutionResult,
    Gripper,
    GripResult,
    JointLimits,
    JointState,
    JointTrajectory,
    RGBDFrame,
    World,
)
from drivers.errors import CellError, ConfigError, DriverError, DriverTimeout
from drivers.registry import DriverContext, available_drivers, create_driver, parse_section

__all__ = [
    "Arm",
    "ArmModel",
    "Camera",
    "CameraIntrinsics",
    "CellError",
    "ConfigError",
    "Driver",
    "DriverContext",
    "DriverError",
    "DriverTimeout",
    "ExecutionOutcome",
    "ExecutionResult",
    "GripResult",
    "Gripper",
    "JointLimits",
    "JointState",
    "JointTrajectory",
    "RGBDFrame",
    "World",
    "available_drivers",
    "create_driver",
    "parse_section",
]
