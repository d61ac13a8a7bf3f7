"""The controller's own settings (the config's ``controller:`` section)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AfterValidator, Field, field_validator

from cell.executive.health import HealthParams
from core import FailureKind, StrictParams


def _known_skill(name: str) -> str:
    from cell.executive.registry import skill_class  # the skills import these params

    skill_class(name)
    return name


SkillName = Annotated[str, AfterValidator(_known_skill)]
LADDER: Literal["ladder"] = "ladder"  # the key of ``controller.recovery`` that holds the escalation ladder
RecoveryKey = FailureKind | Literal["ladder"]

# What the cell does after each kind of failure before it looks again (docs/controller.md). Kinds
# not listed need nothing: after a planning failure the arm is still at observe, and failures found
# by verification are found with the arm back at observe.
# ``ladder``: what the cell tries on one object after failures on it, one rung per failure
# remembered there (docs/controller.md, "Escalation"); the last rung repeats. ``[grasp]`` alone
# is the thesis's grasp-only cell.
DEFAULT_RECOVERY: dict[RecoveryKey, tuple[str, ...]] = {
    FailureKind.EMPTY_GRASP: ("open_gripper", "retract", "return_to_observe"),
    FailureKind.SLIP: ("open_gripper", "return_to_observe"),
    LADDER: ("grasp", "grasp_other", "push", "leave"),
}


class ControllerParams(StrictParams):
    concurrency: bool = Field(True, description="perceive the next frame while the arm places")
    plan_ahead: bool = Field(
        True,
        description="plan the next pick's likeliest grasps from the release meanwhile (with concurrency)",
    )
    max_consecutive_failures: int = Field(
        3,
        ge=1,
        description="the stop rule: failed actions in a row (a push that moved its object is not one)",
    )
    max_pushes_per_scene: int = Field(8, ge=0, description="keeps a scene with pushes finite")
    max_pushes_in_a_row: int = Field(
        4,
        ge=1,
        description="pushes with no grasp between them that count as progress; the stop rule counts "
        "each push beyond as a failed action, moved or not (docs/controller.md, 'The nudge loop')",
    )
    memory_change_m: float = Field(
        0.006, gt=0.0, description="depth change that frees a remembered failure (a few sensor sigmas) [m]"
    )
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
    recovery: dict[RecoveryKey, tuple[SkillName, ...]] = Field(
        default_factory=lambda: dict(DEFAULT_RECOVERY),
        description="failure kind -> recovery skills run in order (built-in names or module:Class); "
        "ladder -> the escalation rungs per object; keys given here replace their default, "
        "the others keep it",
    )

    @field_validator("recovery", mode="after")
    @classmethod
    def _over_defaults(cls, value: dict[RecoveryKey, tuple[str, ...]]) -> dict[RecoveryKey, tuple[str, ...]]:
        from cell.executive.registry import skill_class
        from cell.executive.skills.ladder import Rung

        merged = {**DEFAULT_RECOVERY, **value}
        for key, names in merged.items():
            for i, name in enumerate(names):
                is_rung = issubclass(skill_class(name), Rung)
                if key == LADDER and not is_rung:
                    raise ValueError(f"ladder[{i}]: {name!r} is not a ladder rung")
                if key != LADDER and is_rung:
                    raise ValueError(f"{key}[{i}]: {name!r} is a ladder rung, not a recovery skill")
        if not merged[LADDER]:
            raise ValueError("ladder: needs at least one rung")
        return merged

    @property
    def ladder(self) -> tuple[str, ...]:
        """The escalation ladder's rung names, first rung first."""
        return self.recovery[LADDER]
