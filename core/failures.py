"""How an attempt failed: the thesis's failure kinds (table 4.3) and the cell's own."""

from __future__ import annotations

import enum


class FailureKind(enum.StrEnum):
    """Why an attempt did not end with one object held out of the pick bin.

    Raised by motion (a plan that cannot be made), set by the controller's skills (what the
    sensors showed), and counted by the metrics; the value is what the journal records.
    """

    NO_FEASIBLE_GRASP = "no_feasible_grasp"  # no validated grasp in the frame (and no push either)
    PUSH_NO_EFFECT = "push_no_effect"  # a push's target did not move (the next frame's depth)
    UNREACHABLE = "unreachable"  # IK or joint limits refuse every candidate
    PLAN_COLLISION = "plan_collision"  # every plan puts the robot into the cell model
    EMPTY_GRASP = "empty_grasp"  # the fingers closed on nothing
    SLIP = "slip"  # lost the object while lifting or transferring
    MULTIPLE_OBJECTS = "multiple_objects"  # more than one object left the bin
    NAN_DEPTH = "nan_depth"  # every candidate had invalid depth under it
    NOT_REMOVED = "not_removed"  # held through transfer, yet the region is still in the bin
    CAMERA_BLIND = "camera_blind"  # the frame was unusable (blind, stale or frozen)
    FAULT = "fault"  # a device failed
