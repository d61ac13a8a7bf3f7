"""Planning the next pick while the arm finishes this one.

The next frame is captured and perceived while the arm carries its object out
(:mod:`cell.executive.skills.perceive`). Once that detection is in, a lookahead plans the frame's
likeliest grasps (each object's grasps in the ranking's order, objects with fewer remembered
failures first, as the ladder's grasping rungs try them) from where this pick will end: the
joints its place phase ends at (the release's, or the depart's above it), the fingers at the
release opening. It plans on a thread of its own, with its own
kinematics and collision model (pinocchio's data and the model's finger opening are not shared),
until one grasp plans.

Planning the next attempt takes a grasp's plan or refusal from the lookahead where the lookahead
planned that grasp from the joints and opening the arm really has; the arm then waits only for
what is left of the lookahead's compute time on the drivers' clock. Any other grasp is planned
there and then. Which grasps are taken never depends on the thread's timing (a grasp the
lookahead planned is waited for if need be, and the failures it skips are those of the memory as
the frame leaves it, copied when it starts), so a run still reproduces from its seed.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from cell.camera_view import arm_in_view
from cell.executive.context import Perceived, PerceptionJob
from cell.executive.memory import FailureMemory
from cell.executive.place_fill import PlaceFill
from cell.executive.rig import Rig
from core import FloatArray
from motion.collision import CellCollisionModel, layout_boxes
from motion.errors import MotionError
from motion.kinematics import ArmKinematics
from motion.plan import PickPlan, plan_pick
from perception.types import Detection, GraspPose

# The arm stands this close to the lookahead's start for its plans to be taken: well inside the
# drivers' start tolerance (0.01-0.02 rad), so a plan from the planned joints runs as planned.
START_MATCH_RAD = 2e-3
START_MATCH_M = 1e-3  # and the fingers' opening this close to the release opening [m]

PlanOutcome = PickPlan | MotionError


@dataclass(frozen=True)
class PlanningModel:
    """Kinematics and a collision model for planning beside the rig's, and the one thread that
    plans with them (one plan at a time: a lookahead that was stopped finishes its plan first)."""

    kin: ArmKinematics
    collision: CellCollisionModel
    thread: ThreadPoolExecutor

    @classmethod
    def of(cls, rig: Rig) -> PlanningModel:
        """The rig's second planning model (built on first use, then kept with the rig)."""
        kept = rig.spare_models.get("lookahead")
        if isinstance(kept, PlanningModel):
            return kept
        kin = ArmKinematics(rig.kin.spec, rig.kin.T_world_base)
        collision = CellCollisionModel(kin, layout_boxes(rig.layout), rig.hand)
        model = cls(kin, collision, ThreadPoolExecutor(max_workers=1, thread_name_prefix="lookahead"))
        rig.spare_models["lookahead"] = model
        return model


@dataclass(frozen=True)
class Planned:
    """One grasp the lookahead planned: its plan or the planner's refusal, and when it was done.

    Attributes:
        done_at: Drivers' clock [s] at which the lookahead had it: the detection's time plus the
            thread's compute time up to and including this grasp.
    """

    outcome: PlanOutcome
    done_at: float


class Lookahead:
    """The next pick's likeliest grasps, planned from this pick's end while the arm places."""

    def __init__(
        self,
        rig: Rig,
        q_start: FloatArray,
        width_m: float,
        fill: PlaceFill,
        pending: tuple[int, float] | None,
    ) -> None:
        self.q_start = np.asarray(q_start, dtype=float)
        self.width_m = width_m
        self.fill, self.pending = fill, pending
        self.detection: Detection | None = None
        self.grasps: list[GraspPose] = []  # in the order planned
        self._rig = rig
        self._stop = threading.Event()
        self._planned: list[asyncio.Future[Planned | None]] = []
        self._ready: asyncio.Task[None] | None = None

    @classmethod
    def start(
        cls,
        rig: Rig,
        job: PerceptionJob,
        memory: FailureMemory,
        q_start: FloatArray,
        width_m: float,
        fill: PlaceFill,
        pending: tuple[int, float] | None,
    ) -> Lookahead:
        """Begin planning from joints ``q_start`` [rad], the fingers ``width_m`` [m] apart, once
        ``job``'s detection is in; each plan releases where ``fill`` (a copy: it does not change
        while the lookahead runs) has room, the object of this pick (``pending``: its spot and
        height, None where ``fill`` counts it already) let go by then."""
        lookahead = cls(rig, q_start, width_m, fill, pending)
        # The memory as the frame leaves it, taken now: the attempt under way is judged (and its
        # failure remembered) before or after the detection is in, as the threads happen to run.
        seen = memory.as_seen_in(job.frame.depth)
        lookahead._ready = asyncio.ensure_future(lookahead._prepare(job, seen))
        return lookahead

    async def _prepare(self, job: PerceptionJob, memory: FailureMemory) -> None:
        from cell.executive.skills.ladder import release_for  # the ladder plans with this module
        from cell.executive.skills.plan import targets_of

        try:
            detection, seconds = await asyncio.shield(job.future)
        except Exception:  # detecting will say what went wrong; nothing to plan ahead
            return
        rig = self._rig
        perceived = Perceived(job.frame, detection, 1000 * seconds, 0.0)
        targets = [t for t in targets_of(rig, perceived, memory) if not t.failures]
        grasps = [g for t in targets for g in t.grasps][: rig.params.grasp_tries]
        if not grasps or self._stop.is_set():
            return
        loop = asyncio.get_running_loop()
        self.detection, self.grasps = detection, grasps
        self._planned = [loop.create_future() for _ in grasps]
        model = PlanningModel.of(rig)
        view, radius = rig.calibrated.view, rig.params.arm_radius_m
        # Chosen here, on the event loop: the fill changes there as objects are let go.
        releases = [release_for(rig, self.fill, perceived, g, self.pending) for g in grasps]
        params, t_ready = rig.motion, job.t_capture + seconds

        def release_clear(q: FloatArray) -> bool:
            return not arm_in_view(model.kin, q, view, radius)

        def work() -> None:
            spent, done = 0.0, False
            for k, (grasp, (place, carry)) in enumerate(zip(grasps, releases, strict=True)):
                if done or self._stop.is_set():  # after the first plan, or stopped: not planned
                    self._hand_over(loop, k, None)
                    continue
                t0 = time.thread_time()
                outcome: PlanOutcome
                try:
                    outcome = plan_pick(
                        model.kin,
                        model.collision,
                        self.q_start,
                        grasp.tcp_pose(),
                        grasp.opening,
                        place.position,
                        params,
                        carry,
                        self.width_m,
                        release_clear,
                    )
                except MotionError as exc:
                    outcome = exc
                spent += time.thread_time() - t0
                self._hand_over(loop, k, Planned(outcome, t_ready + spent))
                done = isinstance(outcome, PickPlan)  # the attempt takes the first that plans

        try:
            await asyncio.shield(loop.run_in_executor(model.thread, work))
        except Exception as exc:  # a bug in planning: the attempt that waits for it meets it
            for future in self._planned:
                if not future.done():
                    future.set_exception(exc)

    def _hand_over(self, loop: asyncio.AbstractEventLoop, k: int, planned: Planned | None) -> None:
        """Give the ``k``-th result to the event loop's side (nothing once the loop is gone)."""

        def settle() -> None:
            if not self._planned[k].done():
                self._planned[k].set_result(planned)

        with contextlib.suppress(RuntimeError):  # the loop closed (the cell stopped): nobody waits
            loop.call_soon_threadsafe(settle)

    async def take(
        self, grasp: GraspPose, detection: Detection, q_now: FloatArray, width_now_m: float | None
    ) -> PlanOutcome | None:
        """The lookahead's plan or refusal of ``grasp`` of ``detection``, the arm at ``q_now``
        [rad] with the fingers ``width_now_m`` [m] apart, the arm's wait for it charged; None
        where the lookahead did not plan that (another frame, another start, a grasp it did not
        reach)."""
        if self._ready is None or self._stop.is_set():
            return None
        await asyncio.shield(self._ready)
        if detection is not self.detection or width_now_m is None:
            return None
        if abs(width_now_m - self.width_m) > START_MATCH_M:
            return None
        if float(np.abs(np.asarray(q_now, dtype=float) - self.q_start).max()) > START_MATCH_RAD:
            return None
        k = next((i for i, g in enumerate(self.grasps) if g is grasp), None)
        if k is None:
            return None
        planned = await asyncio.shield(self._planned[k])
        if planned is None:
            return None
        self._rig.charge(planned.done_at - self._rig.now())
        return planned.outcome

    def stop(self) -> None:
        """No more plans: the attempt is planned, or the scene ended (a plan under way finishes)."""
        self._stop.set()
        if self._ready is not None and not self._ready.done():
            self._ready.cancel()  # a plan already on the thread still finishes there
