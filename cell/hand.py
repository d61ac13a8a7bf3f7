"""The one gripper model of a cell, built from its robot's gripper spec and its config's margins.

Perception's validation and the planner's collision check both take the :class:`HandModel`
made here, so neither keeps its own copy of the gripper's sizes.
"""

from __future__ import annotations

from cell.config import CellConfig
from core import ConfigError
from core.gripper import GripperSpec, HandModel
from motion.plan import PlanParams
from motion.robots import robot_spec
from perception.pipeline import PerceptionParams


def hand_model(gripper: GripperSpec, perception: PerceptionParams, motion: PlanParams) -> HandModel:
    """The hand: the robot's gripper, the cell's opening margin, the planner's approach length."""
    return HandModel(gripper, perception.grasp.opening_margin_m, motion.pregrasp_height_m)


def config_robot(config: CellConfig) -> str:
    """The robot named by a config's arm section (``arm.robot``).

    Raises:
        ConfigError: The config has no arm section naming a robot.
    """
    arm = config.drivers.get("arm")
    robot = getattr(arm.params, "robot", None) if arm is not None else None
    if not isinstance(robot, str):
        raise ConfigError(config.path, "arm.robot", "this command needs an arm section naming its robot")
    return robot


def config_hand(config: CellConfig) -> HandModel:
    """The hand of a config's robot (:func:`hand_model`)."""
    return hand_model(robot_spec(config_robot(config)).gripper, config.perception, config.motion)
