"""Hardware behind interfaces: cameras, arms, grippers, and the registry that builds them.

The data types crossing the interfaces (frames, joint states, trajectories) and the errors are
the leaf package's: ``from core import RGBDFrame, DriverError``.
"""

from drivers.base import Arm, Camera, Driver, Gripper, World
from drivers.registry import DriverContext, available_drivers, create_driver, parse_section

__all__ = [
    "Arm",
    "Camera",
    "Driver",
    "DriverContext",
    "Gripper",
    "World",
    "available_drivers",
    "create_driver",
    "parse_section",
]
