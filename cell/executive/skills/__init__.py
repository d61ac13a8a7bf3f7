"""The controller's skills: one module per state's work (docs/controller.md lists them)."""

from cell.executive.skills.calibrate import Calibrate
from cell.executive.skills.execute import ExecutePhase
from cell.executive.skills.hold import Hold
from cell.executive.skills.ladder import GraspOtherRung, GraspRung, LeaveRung, PushRung, Rung
from cell.executive.skills.perceive import Capture, Detect
from cell.executive.skills.plan import PlanPick
from cell.executive.skills.push import ExecutePush
from cell.executive.skills.recover import OpenGripper, Recover, Retract, ReturnToObserve
from cell.executive.skills.verify import Verify

__all__ = [
    "Calibrate",
    "Capture",
    "Detect",
    "ExecutePhase",
    "ExecutePush",
    "GraspOtherRung",
    "GraspRung",
    "Hold",
    "LeaveRung",
    "OpenGripper",
    "PlanPick",
    "PushRung",
    "Recover",
    "Retract",
    "ReturnToObserve",
    "Rung",
    "Verify",
]
