"""``pushing``: run a push's plan — close (beside the move above the start where the plan says
so), above the start, down, along the floor — then rise.

The object pushes back: the arm may end the push off its planned joints (an object that would
not slide, a wedge against a wall). The way in may stop short too, where the hand meets what
depth did not show (a box stacked higher than the frame said, one that moved since): then the
stroke is not run (``start_error_rad`` in the journal), and the push is judged like any other.
So the rise is planned afresh from the joints measured after the push (straight back out along
the hand's approach axis by the plan's pre-grasp distance), checked against the cell model like
every plan, then the arm goes back to observe. The push is judged on the next frame
(``verifying``): its target moved or not (:func:`perception.change.region_moved`). Nothing is held,
so no grip is checked here.
"""

from __future__ import annotations

import numpy as np

from cell.executive.context import SkillContext
from cell.executive.skill import Skill
from cell.executive.skills.execute import run_recorded
from cell.executive.skills.plan import leave_view
from cell.executive.steps import Beside
from cell.executive.table import Outcome
from core import StepName
from motion.plan import Step, check_collisions
from motion.trajectory import cartesian_line

# A push that goes as planned, drags pressed into a box top included, ends within 3e-4 rad of its
# planned joints (105 pushes of two sim runs); a way in further off than this met something there
# that depth did not show, and the arm would refuse the stroke from the planned start (the real
# guard's default start tolerance).
BLOCKED_RAD = 0.01


class ExecutePush(Skill):
    """The push plan's steps up to the push itself, then a rise from where the arm is, timed on
    the drivers' clock."""

    name = "execute_push"

    async def run(self, ctx: SkillContext) -> Outcome:
        rig, attempt = ctx.rig, ctx.scene.current_attempt()
        record, motion = attempt.record, rig.motion
        steps = [s for s in attempt.steps if s.name not in (StepName.LIFT, StepName.RETREAT)]
        beside = Beside()
        pushed = steps[-1].trajectory  # the stroke, unless the way in stops short of it
        try:
            for step in steps:
                if step.overlap:  # the fingers close beside the move to the pre-grasp (both timed)
                    await beside.start(run_recorded(ctx, step))
                    continue
                if step.name is StepName.PUSH and step.trajectory is not None:
                    q = (await rig.arm.joint_state()).position
                    off = float(np.abs(q - step.trajectory.positions[0]).max())
                    if off > BLOCKED_RAD:  # the way in met what depth did not show: no stroke
                        pushed = None
                        if record.push is not None:
                            record.push["start_error_rad"] = round(off, 4)
                        break
                await run_recorded(ctx, step)
                await beside.join()
        finally:
            await beside.cancel()
        q = (await rig.arm.joint_state()).position
        if pushed is not None and record.push is not None:  # how far the object held the arm back [rad]
            record.push["end_error_rad"] = round(float(np.abs(q - pushed.positions[-1]).max()), 4)
        q = rig.kin.clip(q)  # the arm may stand a hair past a limit it was pushed against
        T = rig.kin.fk(q)
        T_up = T.copy()
        T_up[:3, 3] -= motion.pregrasp_height_m * T[:3, 2]
        rise = Step(
            StepName.LIFT,
            cartesian_line(
                rig.kin,
                q,
                T,
                T_up,
                motion.control_dt_s,
                motion.line_speed_m_s,
                motion.line_accel_m_s2,
                "lift",
            ),
        )
        rig.collision.set_opening(rig.kin.spec.gripper.closed_width_m)
        check_collisions(rig.collision, rise, motion.collision_step_s)  # MotionError: the cell faults
        await run_recorded(ctx, rise)
        t0 = rig.now()
        # Out of the camera's view for the next frame: only as far as that with concurrency on
        # (the next action starts from there), to observe otherwise.
        q = (await rig.arm.joint_state()).position
        out = leave_view(rig, q, rig.kin.spec.gripper.closed_width_m) if rig.params.concurrency else None
        if out is None:
            await rig.move_to_observe()
        else:
            await run_recorded(ctx, Step(StepName.RETREAT, out))
        record.phases[StepName.RETREAT] = round(rig.now() - t0, 4)
        record.motion_s += rig.now() - t0 if out is None else 0.0
        return Outcome.PUSHED
