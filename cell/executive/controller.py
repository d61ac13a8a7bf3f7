"""The executive: the state machine runs the cell, one skill per state.

Entering a state starts its skill in a task (the state's ``on_enter``); when the skill ends, its
outcome is the trigger the executive fires next, and the outcome table says where that leads. A
state without a skill (ready, done, failed, stopped, fault) rests. Commands come from the command
table: ``pause`` and ``stop`` wait in the inbox for the next boundary, ``resume`` and ``stop``
end the paused hold, and ``estop`` acts at once from any state: the running skill is cancelled
(it can command nothing more), the arm's stop is commanded, and the machine goes to ``stopped``.

It decides only from what real hardware gives it (DESIGN.md section 3) and reports everything on
the event stream. Triggers are fired one at a time under a lock, from whichever task fires them.
"""

from __future__ import annotations

import asyncio
import logging
import time
from typing import Any

from cell.controller_params import ControllerParams
from cell.events import CommandTaken, Ending, EventStream, FaultRaised, SceneEnded, SceneStarted, StateChanged
from cell.executive.bindings import bind_skills
from cell.executive.commands import CommandInbox
from cell.executive.context import SceneContext, SkillContext
from cell.executive.machine import build_machine
from cell.executive.rig import Rig
from cell.executive.skill import Skill, SkillRun
from cell.executive.table import (
    BOUNDARY_STATES,
    CALIBRATE_TRIGGER,
    FAULT_TRIGGER,
    Command,
    Outcome,
    State,
)
from cell.hardware import CellDrivers
from core import CellError, CellLayout, DriverError
from motion.collision import CellCollisionModel, layout_boxes
from motion.kinematics import ArmKinematics
from motion.plan import PlanParams
from motion.robots import robot_spec
from perception.pipeline import PerceptionParams

log = logging.getLogger(__name__)

ESTOP_SETTLE_S = 1.0  # an e-stop waits this long [s] (wall) for the cancelled skill to unwind
ENDING_OF_STATE = {
    State.DONE: Ending.CLEARED,
    State.FAILED: Ending.GAVE_UP,
    State.STOPPED: Ending.STOPPED,
    State.FAULT: Ending.FAULT,
}


class CellFault(CellError):
    """The cell stopped in ``fault``: a driver failed. The arm was stopped first."""


class Controller:
    """Clears the pick bin of a cell with the drivers it is given."""

    def __init__(
        self,
        cell_id: str,
        drivers: CellDrivers,
        layout: CellLayout,
        perception: PerceptionParams,
        motion: PlanParams,
        params: ControllerParams,
        events: EventStream,
    ) -> None:
        if drivers.arm is None or drivers.gripper is None:
            raise CellError(f"{cell_id}: a controller needs an arm and a gripper")
        kin = ArmKinematics(robot_spec(drivers.arm.model.robot), drivers.arm.model.T_world_base)
        self.rig = Rig(
            cell_id,
            drivers.arm,
            drivers.gripper,
            drivers.camera,
            drivers.world,
            kin,
            CellCollisionModel(kin, layout_boxes(layout)),
            layout,
            perception,
            motion,
            params,
            events,
        )
        self.cell_id, self.events = cell_id, events
        self.inbox = CommandInbox()
        self.skills: dict[State, Skill] = bind_skills(params)
        self.model, self.machine = build_machine(self._entered)
        self.start_gate: asyncio.Event | None = None  # set: scenes wait for a start command
        self.scene: SceneContext | None = None
        self._run: SkillRun | None = None
        self._lock = asyncio.Lock()
        self._estopped = False
        self._estop_done = asyncio.Event()
        self._previous = State.IDLE.value

    @property
    def state(self) -> str:
        return self.model.state

    # --- the machine -----------------------------------------------------------------------------

    def _entered(self, event: Any) -> None:
        """``on_enter`` of every leaf state: journal the change at this instant, then start the
        state's skill (if it has one), so the state's time is its skill's time."""
        source, self._previous = self._previous, self.model.state
        state = State(self.model.state)
        self.events.emit(StateChanged(event.event.name, source, state, self.rig.now()))
        skill = self.skills.get(state)
        if skill is not None and not self._estopped:
            self._run = SkillRun(skill, state, SkillContext(self.rig, self.inbox, self.scene))

    async def _fire(self, trigger: str) -> None:
        async with self._lock:
            if not self._estopped:
                await self.model.trigger(trigger)

    async def _drive(self) -> None:
        """Await each skill and fire its outcome, until a state without a skill is entered."""
        while (run := self._run) is not None:
            await run.finished()
            self._run = None
            if self._estopped:
                return
            outcome = run.task.result()  # a skill's error propagates from here
            await self._fire(self._deferred(run.state, outcome))

    def _deferred(self, state: State, outcome: Outcome) -> str:
        """At a boundary a pending stop or pause replaces the outcome (the stop rule wins)."""
        if state in BOUNDARY_STATES and outcome is not Outcome.GAVE_UP:
            if self.inbox.take(Command.STOP):
                return Command.STOP
            if state is not State.CALIBRATING and self.inbox.take(Command.PAUSE):
                return Command.PAUSE
        return outcome

    # --- calibration and scenes ------------------------------------------------------------------

    async def calibrate(self) -> None:
        """Arm to observe, background from frames of the empty bin; ends in ``ready``.

        Raises:
            CellFault: A driver failed (state ``fault``, arm stopped, journaled).
        """
        await self._guarded(self._calibrate())

    async def _calibrate(self) -> None:
        await self._fire(CALIBRATE_TRIGGER)
        await self._drive()

    async def run_scene(self, scene: int) -> Ending:
        """Clear the bin until it is empty, the stop rule ends the scene, or a command stops it.

        Raises:
            CellFault: A driver failed (state ``fault``, arm stopped, journaled).
        """
        if self.start_gate is not None:
            await self.start_gate.wait()
        if self._estopped or self.state == State.STOPPED:
            return Ending.ESTOPPED if self._estopped else Ending.STOPPED
        context = SceneContext(scene, self.rig.now())
        self.scene = context
        self.inbox.discard(Command.PAUSE, Command.RESUME)
        self.events.emit(SceneStarted(scene, context.t_start))
        await self._guarded(self._scene())
        if self._estopped:
            await self._estop_done.wait()
        ending = Ending.ESTOPPED if self._estopped else ENDING_OF_STATE[State(self.state)]
        self.events.emit(
            SceneEnded(
                scene,
                context.cleared,
                context.attempts,
                self.rig.now() - context.t_start,
                time.perf_counter() - context.wall0,
                ending,
                self.rig.now(),
            )
        )
        if self.inbox.take(Command.STOP) and self.state in (State.DONE, State.FAILED):
            await self._fire(Command.STOP)
        return ending

    async def _scene(self) -> None:
        await self._fire(Command.START)
        await self._drive()

    async def _guarded(self, work: Any) -> None:
        """Run ``work``; a failure stops the arm, journals a fault and enters ``fault``."""
        try:
            await work
        except asyncio.CancelledError:
            await self._cancel_run()
            raise
        except (DriverError, OSError) as exc:
            await self._fault(exc)
            raise CellFault(f"{self.cell_id}: {exc}") from exc
        except Exception as exc:  # a bug: still stop the arm and journal it, then let it show
            await self._fault(exc)
            raise

    async def _cancel_run(self) -> None:
        run, self._run = self._run, None
        if run is not None:
            run.cancel()
            await run.finished(ESTOP_SETTLE_S)

    async def _fault(self, exc: BaseException) -> None:
        await self._cancel_run()
        try:
            await self.rig.arm.stop()
        finally:
            self.events.emit(FaultRaised(str(exc), type(exc).__name__, self.rig.now()))
            async with self._lock:
                await self.model.trigger(FAULT_TRIGGER)

    # --- commands ----------------------------------------------------------------------------------

    async def command(self, name: str) -> tuple[bool, str]:
        """Apply an operator command; returns (accepted, reason) and changes nothing if refused."""
        try:
            command = Command(name)
        except ValueError:
            return False, f"unknown command {name!r}"
        if command is Command.ESTOP:
            await self.estop()
            return True, "emergency stop: arm stopped"
        if not await self.model.may_trigger(command):
            return False, f"{name} is not valid in state {self.state}"
        if command is Command.START:
            if self.start_gate is None or self.start_gate.is_set():
                return False, "this session starts its scenes itself"
            self.start_gate.set()
        elif command is Command.STOP and self.state in (State.READY, State.DONE, State.FAILED):
            await self._fire(Command.STOP)  # nothing runs: stop now
            if self.start_gate is not None:
                self.start_gate.set()  # a scene waiting for start wakes up to end
        else:
            self.inbox.post(command)
        self.events.emit(CommandTaken(name, self.state, self.rig.now()))
        return True, "accepted"

    async def estop(self) -> None:
        """Stop the arm now, from any state; the cell ends in ``stopped`` and moves no more."""
        self.events.emit(CommandTaken(Command.ESTOP, self.state, self.rig.now()))
        self._estopped = True
        run = self._run
        if run is not None:
            run.cancel()  # only a request: the skill runs no further step...
        try:
            await self.rig.arm.stop()  # ...and the arm's stop goes out at once
        finally:
            if run is not None:
                await run.finished(ESTOP_SETTLE_S)
            async with self._lock:
                if self.state != State.STOPPED:
                    await self.model.trigger(Command.ESTOP)
            if self.start_gate is not None:
                self.start_gate.set()
            self._estop_done.set()
