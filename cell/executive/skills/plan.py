"""``planning``: the attempt begins; plan the best-ranked grasp that can be planned.

Each grasp the planner refuses (unreachable, a collision in the cell model, a limit) is a
rejection with its reason in the attempt's rejection counts (``planner_<kind>``); when no grasp
of the frame can be planned the first refusal is the attempt's failure. A refused grasp was
never tried on the object, so it does not enter the failure memory. Planning time is charged
to the clock.
"""

from __future__ import annotations

import asyncio
import time

from cell.camera_view import split_for_capture
from cell.executive.context import SkillContext
from cell.executive.rig import Rig
from cell.executive.skill import Skill
from cell.executive.table import Outcome
from core import CellError, FailureKind
from motion.errors import MotionError
from motion.plan import PickPlan, plan_pick
from perception.report import grasp_json
from perception.types import GraspPose


class PlanPick(Skill):
    """Begin an attempt from the latest detection and plan its best-ranked plannable grasp."""

    name = "plan"

    async def run(self, ctx: SkillContext) -> Outcome:
        scene, rig = ctx.scene, ctx.rig
        perceived = scene.perceived
        if perceived is None:
            raise CellError("planning entered without a detection (a table error)")
        attempt = ctx.begin_attempt(perceived)
        record, detection = attempt.record, perceived.detection
        if not detection.grasps:
            nan = record.rejected.get("nan_depth", 0)
            only_nan = nan > 0 and nan == sum(record.rejected.values())
            record.failure = FailureKind.NAN_DEPTH if only_nan else FailureKind.NO_FEASIBLE_GRASP
            record.detail = detection.reason
            return Outcome.FAILED
        tries = detection.grasps[: rig.params.grasp_tries]
        plan, grasp, refusals = await plan_first(rig, tries)
        for kind, _ in refusals:
            key = f"{PLANNER_REJECTION}{kind.value}"
            record.rejected[key] = record.rejected.get(key, 0) + 1
        if plan is None or grasp is None:
            record.failure, record.detail = refusals[0] if refusals else (FailureKind.NO_FEASIBLE_GRASP, "")
            return Outcome.FAILED
        attempt.plan, attempt.grasp = plan, grasp
        record.grasp = grasp_json(grasp)
        calibration = rig.calibrated
        if rig.params.concurrency:
            attempt.steps, attempt.capture_at = split_for_capture(
                plan.steps, rig.kin, calibration.view, rig.params.arm_radius_m
            )
        else:
            attempt.steps = list(plan.steps)
        return Outcome.PLANNED


PLANNER_REJECTION = "planner_"  # rejection counts of grasps the planner refused, by failure kind


async def plan_first(
    rig: Rig, grasps: list[GraspPose]
) -> tuple[PickPlan | None, GraspPose | None, list[tuple[FailureKind, str]]]:
    """The first of ``grasps`` that can be planned, with its plan, and the refusals before it
    (failure kind and the planner's reason, in the order tried)."""
    q = (await rig.arm.joint_state()).position
    refusals: list[tuple[FailureKind, str]] = []
    for grasp in grasps:
        t0 = time.perf_counter()
        try:
            plan = plan_pick(
                rig.kin, rig.collision, q, grasp.tcp_pose(), grasp.opening, rig.place_position, rig.motion
            )
            return plan, grasp, refusals
        except MotionError as exc:
            refusals.append((exc.kind, str(exc)))
        finally:
            rig.charge(time.perf_counter() - t0)
        await asyncio.sleep(0)  # commands (an e-stop) are served between plans
    return None, None, refusals
