"""The controller's own settings (the config's ``controller:`` section)."""

from __future__ import annotations

from typing import Annotated

from pydantic import AfterValidator, Field, field_validator

from cell.executive.health import HealthParams
from core import FailureKind, StrictParams


def _known_skill(name: str) -> str:
    from cell.executive.registry import skill_class  # the skills import these params

    skill_class(name)
    return name


SkillName = Annotated[str, AfterValidator(_known_skill)]

# What the cell does after each kind of failure before it looks again (docs/controller.md). Kinds
# not listed need nothing: after a planning failure the arm is still at observe, and failures found
# by verification are found with the arm back at observe.
DEFAULT_RECOVERY: dict[FailureKind, tuple[str, ...]] = {
    FailureKind.EMPTY_GRASP: ("open_gripper", "retract", "return_to_observe"),
    FailureKind.SLIP: ("open_gripper", "return_to_observe"),
}


class ControllerParams(StrictParams):
    concurrency: bool = Field(True, description="perceive the next frame while the arm places")
    max_consecutive_failures: int = Field(3, ge=1, description="the thesis's stop rule")
    max_attempts_per_scene: int = Field(60, ge=1)
    background_frames: int = Field(3, ge=1)
    grasp_tries: int = Field(20, ge=1, description="ranked grasps planned before an attempt fails")
    camera_frame_s: float = Field(1 / 30, ge=0.0, description="charged per capture (Kinect frame period)")
    removal_margin_m: float = Field(0.01, gt=0.0, description="region gone: this far below its height")
    grip_force_n: float = Field(40.0, gt=0.0)
    arm_radius_m: float = Field(
        0.06, ge=0.0, description="arm links as balls of this radius when testing the camera's view [m]"
    )
    min_region_px_cleared: int = Field(30, ge=1, description="smaller leftovers do not count as objects [px]")
    health: HealthParams = Field(HealthParams(), description="when a frame is unusable (docs/reliability.md)")
    recovery: dict[FailureKind, tuple[SkillName, ...]] = Field(
        default_factory=lambda: dict(DEFAULT_RECOVERY),
        description="failure kind -> recovery skills run in order (built-in names or module:Class); "
        "kinds given here replace their default, the others keep it",
    )

    @field_validator("recovery", mode="after")
    @classmethod
    def _over_defaults(cls, value: dict[FailureKind, tuple[str, ...]]) -> dict[FailureKind, tuple[str, ...]]:
        return {**DEFAULT_RECOVERY, **value}
