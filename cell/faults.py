"""The config's ``faults:`` section: faults to inject into a simulated cell (off by default).

Each fault fires once, when the cell enters ``phase`` during attempt ``at_attempt`` (with no
phase: as that attempt begins). The lab applies them (:mod:`cell.lab.faults`) by wrapping the sim
drivers at their interfaces, so the controller meets them exactly as it would meet a failing
device: docs/reliability.md lists what each does and how the cell ends.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from core import StrictParams

FaultKind = Literal[
    "camera_dropout",  # a burst of frames losing most of their depth pixels
    "camera_nan",  # frames with no depth at all
    "camera_frozen",  # the camera hands over its previous frame again
    "camera_delay",  # frames arrive late (older than they should be)
    "camera_error",  # the camera raises DriverError
    "arm_protective_stop",  # the arm stops itself mid-motion and refuses to move
    "arm_error",  # the arm's link fails mid-motion (DriverError; the robot stops itself)
    "gripper_no_close",  # the fingers do not close
    "gripper_wrong_width",  # the width sensor reads wide by an offset
    "gripper_error",  # the gripper raises DriverError
    "bus_loss",  # the cell's Zenoh session is gone
]
Phase = Literal[
    "planning",
    "approach",
    "grasp",
    "lift",
    "transfer",
    "place",
    "retreat",
    "recovering",
    "capturing",
    "detecting",
    "verifying",
]


class FaultSpec(StrictParams):
    """One fault to inject."""

    kind: FaultKind
    name: str = Field("", description="how reports name it (default: the kind)")
    at_attempt: int = Field(1, ge=1, description="during this attempt of the scene")
    phase: Phase | None = Field(
        None, description="when the cell enters this state (default: as the attempt begins)"
    )
    frames: int = Field(3, ge=1, description="camera faults: how many frames it lasts")
    dropout_share: float = Field(0.9, gt=0.0, le=1.0, description="camera_dropout: share of pixels lost")
    delay_s: float = Field(2.0, gt=0.0, description="camera_delay: how late the frames arrive [s]")
    after_s: float = Field(0.2, ge=0.0, description="arm faults: this far into the motion [s]")
    width_offset_m: float = Field(0.02, description="gripper_wrong_width: the sensor's error [m]")

    @property
    def label(self) -> str:
        return self.name or self.kind

    @property
    def state(self) -> str | None:
        """The controller state whose entry fires the fault (None: the attempt's start)."""
        if self.phase is None:
            return None
        executing = ("approach", "grasp", "lift", "transfer", "place", "retreat")
        return f"running_executing_{self.phase}" if self.phase in executing else f"running_{self.phase}"
