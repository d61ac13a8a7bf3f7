"""The gripper as perception measures it: sizes from the robot's gripper spec, margins per cell.

Sizes are never configured here: :class:`GripperGeometry` is derived from the one gripper model
(:class:`core.gripper.HandModel`) that the planner checks collisions with. The config section
``perception.grasp`` (:class:`GraspParams`) holds only what a cell chooses: margins, how deep
the fingertips go, and the tilt search.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import Field

from core.gripper import TIP_BELOW_TCP_M, HandModel
from core.params import StrictParams


class GraspParams(StrictParams):
    """What a cell chooses about its grasps (config ``perception.grasp``); sizes come from the robot."""

    contact_margin_m: float = Field(
        0.006, ge=0.0, description="gap left between each finger and the object when trimming [m]"
    )
    clearance_m: float = Field(0.01, ge=0.0, description="surface under a finger below the grasp [m]")
    finger_depth_m: float = Field(
        0.035, gt=0.0, description="deepest the fingertips reach below an object's top [m]"
    )
    min_grip_depth_m: float = Field(
        0.012,
        gt=0.0,
        description="the hand rises clear of what is under the palm to no less than this grip [m]",
    )
    floor_margin_m: float = Field(
        0.005, ge=0.0, description="fingertips stay this far above the bin floor and what is under them [m]"
    )
    wall_margin_m: float = Field(
        0.004, ge=0.0, description="the hand stays this far inside the bin's walls [m]"
    )
    surface_margin_m: float = Field(
        0.004, ge=0.0, description="palm and finger bodies stay this far above what depth sees [m]"
    )
    opening_margin_m: float = Field(
        0.004,
        ge=0.0,
        description="the hand is modelled this much wider open than planned (perception and planner) [m]",
    )
    flush_wall_margin_m: float = Field(
        0.003, ge=0.0, description="flush grasps: the wall-side finger runs this far off the wall [m]"
    )
    flush_contact_m: float = Field(
        0.0015, ge=0.0, description="flush grasps: the wall-side finger stays this far off the object [m]"
    )
    max_tilt_deg: float = Field(
        25.0, ge=0.0, le=45.0, description="largest tilt of the approach away from the vertical [deg]; 0 off"
    )
    tilt_step_deg: float = Field(5.0, gt=0.0, le=45.0, description="the tilt search's step [deg]")
    tilt_penalty: float = Field(
        0.25, ge=0.0, description="score lost by a grasp tilted the whole max_tilt_deg (vertical preferred)"
    )


@dataclass(frozen=True)
class GripperGeometry:
    """The gripper's sizes as the candidate generators and validation use them [m].

    Attributes:
        max_opening_m, min_opening_m: Widest opening and the opening with the fingers closed.
        finger_width_m: Across the closing direction. finger_thickness_m: Along it.
        finger_depth_m: Deepest the fingertips reach below an object's top (at most the
            fingers' length less the palm's clearance).
        contact_margin_m, clearance_m, floor_margin_m: The cell's margins (:class:`GraspParams`).
        tcp_to_tip_m: The TCP sits this far above the fingertips.
    """

    max_opening_m: float
    min_opening_m: float
    finger_width_m: float
    finger_thickness_m: float
    finger_depth_m: float
    contact_margin_m: float
    clearance_m: float
    floor_margin_m: float
    tcp_to_tip_m: float = TIP_BELOW_TCP_M

    @classmethod
    def of(cls, hand: HandModel, params: GraspParams) -> GripperGeometry:
        g = hand.spec
        thickness, width, length = g.finger_size_m
        return cls(
            max_opening_m=g.max_width_m,
            min_opening_m=g.closed_width_m,
            finger_width_m=width,
            finger_thickness_m=thickness,
            finger_depth_m=min(params.finger_depth_m, length - params.surface_margin_m),
            contact_margin_m=params.contact_margin_m,
            clearance_m=params.clearance_m,
            floor_margin_m=params.floor_margin_m,
        )
