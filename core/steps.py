"""Names of a pick's steps and of the phases they belong to.

One vocabulary for the planner (which makes the steps), the camera view (which cuts a step where
the arm leaves the camera's view) and the controller (whose ``executing`` states are the phases).
"""

from __future__ import annotations

import enum


class StepName(enum.StrEnum):
    """One step of a pick plan: a trajectory or a gripper action."""

    OPEN = "open"  # open to the grasp's width
    PREGRASP = "pregrasp"  # joint move above the grasp
    APPROACH = "approach"  # straight line down
    CLOSE = "close"
    LIFT = "lift"  # straight line up
    TRANSFER = "transfer"  # joint move above the place bin
    TRANSFER_OUT = "transfer_out"  # the rest of the transfer, once the arm left the camera's view
    RELEASE = "release"
    DEPART = "depart"  # straight up from the release, the fingertips clear of what they let go
    RETREAT = "retreat"  # joint move back to observe
    RETREAT_OUT = "retreat_out"  # the rest of the retreat, once the arm left the camera's view
    PUSH = "push"  # a push: straight along the floor (plan: close, pregrasp, approach, push, lift, retreat)


class Phase(enum.StrEnum):
    """The phases of executing a pick (the controller's ``running_executing_*`` states)."""

    APPROACH = "approach"
    GRASP = "grasp"
    LIFT = "lift"
    TRANSFER = "transfer"
    PLACE = "place"
    RETREAT = "retreat"


PHASE_OF_STEP: dict[StepName, Phase] = {
    StepName.OPEN: Phase.APPROACH,
    StepName.PREGRASP: Phase.APPROACH,
    StepName.APPROACH: Phase.APPROACH,
    StepName.CLOSE: Phase.GRASP,
    StepName.LIFT: Phase.LIFT,
    StepName.TRANSFER: Phase.TRANSFER,
    StepName.TRANSFER_OUT: Phase.TRANSFER,
    StepName.RELEASE: Phase.PLACE,
    StepName.DEPART: Phase.PLACE,
    StepName.RETREAT: Phase.RETREAT,
    StepName.RETREAT_OUT: Phase.RETREAT,
    StepName.PUSH: Phase.APPROACH,  # a push runs in its own state (``pushing``), not in these phases
}

# The second half of a step cut where the arm leaves the camera's view.
OUT_OF_VIEW: dict[StepName, StepName] = {
    StepName.TRANSFER: StepName.TRANSFER_OUT,
    StepName.RETREAT: StepName.RETREAT_OUT,
}
