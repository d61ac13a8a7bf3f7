"""The executive: the state machine runs the cell, one skill per state.

Entering a state starts its skill in a task (the state's ``on_enter``); the skill's outcome is the
trigger fired next, and the outcome table says where it leads. A state without a skill rests.
``pause`` and ``stop`` wait in the inbox for the next boundary, ``resume`` and ``stop`` end the
paused hold; ``estop`` (like a signal) acts at once from any state: the arm's stop is commanded,
the running skill cancelled (it runs no further step), the machine goes to ``stopped``; nothing
moves after. It decides only from what real hardware gives it (DESIGN.md section 3), reports on
the event stream, and fires triggers one at a time under a lock, from whichever task fires them.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable
from typing import Any

from cell.controller_params import ControllerParams
from cell.events import (
    AttemptEnded,
    CommandTaken,
    Ending,
    EventStream,
    FaultRaised,
    Interrupted,
    SceneEnded,
    SceneStarted,
    StateChanged,
)
from cell.executive.bindings import bind_skills
from cell.executive.commands import CommandInbox
from cell.executive.context import SceneContext, SkillContext
from cell.executive.machine import build_machine
from cell.executive.memory import FailureMemory
from cell.executive.place_fill import PlaceFill
from cell.executive.rig import Rig
from cell.executive.skill import Skill, SkillRun
from cell.executive.table import (
    BOUNDARY_STATES,
    CALIBRATE_TRIGGER,
    ENDING_OF_STATE,
    FAULT_TRIGGER,
    INTERRUPT_TRIGGER,
    Command,
    Outcome,
    State,
)
from cell.hardware import CellDrivers
from core import CellError, CellLayout, DriverError, FailureKind
from motion.plan import PlanParams
from perception.pipeline import PerceptionParams

log = logging.getLogger(__name__)

STOP_SETTLE_S = 1.0  # an e-stop waits this long [s] (wall) for the cancelled skill to unwind
STOP_TIMEOUT_S = 2.0  # an arm that has not confirmed its stop after this [s] (wall) is a fault
RESTING = (State.READY, State.DONE, State.FAILED)  # nothing runs: a stop takes effect at once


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
        self.rig = Rig.build(cell_id, drivers, layout, perception, motion, params, events)
        self.cell_id, self.events = cell_id, events
        self.inbox = CommandInbox()
        self.skills: dict[State, Skill] = bind_skills(params)
        self.model, self.machine = build_machine(self._entered)
        self.start_gate: asyncio.Event | None = None  # set: scenes wait for a start command
        self.scene: SceneContext | None = None
        self._run: SkillRun | None = None
        self._lock = asyncio.Lock()
        self._halt: Ending | None = None  # set once by an e-stop or a signal: nothing moves after
        self._halted = asyncio.Event()
        self._previous = State.IDLE.value

    @property
    def state(self) -> str:
        return self.model.state

    @property
    def halt(self) -> Ending | None:
        """How an e-stop or a signal halted the cell (None while it has not been)."""
        return self._halt

    @property
    def takes_scenes(self) -> bool:
        """False once the cell was stopped, e-stopped, interrupted or faulted."""
        return self._halt is None and self.state not in (State.STOPPED, State.FAULT)

    # --- the machine -----------------------------------------------------------------------------

    def _entered(self, event: Any) -> None:
        """``on_enter`` of every leaf state: journal the change at this instant, then start the
        state's skill (if it has one), so the state's time is its skill's time."""
        source, self._previous = self._previous, self.model.state
        state = State(self.model.state)
        self.events.emit(StateChanged(event.event.name, source, state, self.rig.now()))
        skill = self.skills.get(state)
        if skill is not None and self._halt is None:
            self._run = SkillRun(skill, state, SkillContext(self.rig, self.inbox, self.scene))

    async def _fire(self, trigger: str) -> None:
        async with self._lock:
            if self._halt is None:
                await self.model.trigger(trigger)

    async def _drive(self) -> None:
        """Await each skill and fire its outcome, until a state without a skill is entered."""
        while (run := self._run) is not None:
            await run.finished()
            self._run = None
            if self._halt is not None:
                await self._halted.wait()
                return
            outcome = run.task.result()  # a skill's error propagates from here
            await self._fire(self._deferred(run.state, outcome))

    def _deferred(self, state: State, outcome: Outcome) -> str:
        """At a boundary a pending stop or pause replaces the outcome (the stop rule wins)."""
        if state in BOUNDARY_STATES and outcome is not Outcome.GAVE_UP:
            if self.inbox.take(Command.STOP):
                return Command.STOP
            if self.inbox.take(Command.PAUSE):
                self.inbox.discard(Command.RESUME)  # only a resume sent while paused ends it
                return Command.PAUSE
        return outcome

    # --- calibration and scenes ------------------------------------------------------------------

    async def calibrate(self) -> None:
        """Arm to observe, background from frames of the empty bin; ends in ``ready``.

        Raises:
            CellFault: A driver failed (state ``fault``, arm stopped, journaled).
        """
        await self._guarded(self._fire(CALIBRATE_TRIGGER))

    async def run_scene(self, scene: int) -> Ending:
        """Clear the bin until it is empty, the stop rule ends the scene, or a command stops it.

        Raises:
            CellFault: A driver failed (state ``fault``, arm stopped, journaled).
        """
        if self.start_gate is not None:
            await self.start_gate.wait()
        if not self.takes_scenes:
            await self._settled()
            return self._halt or ENDING_OF_STATE[State(self.state)]
        memory = FailureMemory(self.rig.params.memory_change_m)
        context = self.scene = SceneContext(
            scene,
            self.rig.now(),
            memory=memory,
            place_fill=PlaceFill.of(self.rig.place_spots, self.rig.layout),
        )
        self.events.emit(SceneStarted(scene, context.t_start))
        try:
            await self._guarded(self._fire(Command.START))
            await self._settled()
        finally:  # a fault ends the scene too: it is journaled how
            context.drop_lookahead()
            ending = self._halt or ENDING_OF_STATE.get(State(self.state), Ending.FAULT)
            duration, wall = self.rig.now() - context.t_start, time.perf_counter() - context.wall0
            self.events.emit(
                SceneEnded(scene, context.cleared, context.attempts, duration, wall, ending, self.rig.now())
            )
        if self._halt is None and self.state in (State.DONE, State.FAILED):
            await self._guarded(self._park())  # after the scene's time: it is not part of the job
        if self.inbox.take(Command.STOP) and self.state in RESTING:
            await self._fire(Command.STOP)  # the stop asked for during the scene ends the session
        return ending

    async def _park(self) -> None:
        """Back to observe at the end of a scene: its last pick may have skipped the retreat (the
        next frame was already perceived). A stop that cuts the move short is how it ends."""
        try:
            # Checked once the joints are read: no await lies between that and the move's start,
            # so a stop either comes first (no move) or stops the move.
            await self.rig.move_to_observe(lambda: self._halt is not None)
        except DriverError:
            if self._halt is None:
                raise

    async def _settled(self) -> None:
        if self._halt is not None:
            await self._halted.wait()

    async def _guarded(self, first: Awaitable[None]) -> None:
        """Fire the first trigger and drive the skills; a failure stops the arm, journals a fault
        and enters ``fault``."""
        try:
            await first
            await self._drive()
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
            if not await run.finished(STOP_SETTLE_S):
                log.warning(
                    "%s: %s still unwinding after %.1f s", self.cell_id, run.skill.name, STOP_SETTLE_S
                )

    async def _fault(self, exc: BaseException) -> None:
        await self._cancel_run()
        await self.rig.stop_arm(STOP_TIMEOUT_S)
        self.events.emit(FaultRaised(str(exc), type(exc).__name__, self.rig.now()))
        cut = self.scene.cut_short(FailureKind.FAULT, str(exc), self.rig.now()) if self.scene else None
        if cut is not None and self.scene is not None:  # the attempt the fault cut short
            self.events.emit(AttemptEnded(self.scene.scene, cut))
        async with self._lock:
            if self._halt is None:  # after an e-stop the cell stays stopped; the fault is journaled
                await self.model.trigger(FAULT_TRIGGER)

    # --- commands ----------------------------------------------------------------------------------

    async def command(self, name: str) -> tuple[bool, str]:
        """Apply an operator command; returns (accepted, reason) and changes nothing if refused."""
        try:
            command = Command(name)
        except ValueError:
            return False, f"unknown command {name!r}"
        if command is Command.ESTOP:
            return await self.estop()
        async with self._lock:
            applies = await self.model.may_trigger(command)
        if not applies:
            return False, f"{name} is not valid in state {self.state}"
        if command is Command.START:
            if self.start_gate is None or self.start_gate.is_set():
                return False, "this session starts its scenes itself"
            self.start_gate.set()
        elif command is Command.STOP and self.state in RESTING:
            await self._fire(Command.STOP)  # nothing runs: stop now
            if self.start_gate is not None:
                self.start_gate.set()  # a scene waiting for start wakes up to end
        else:
            self.inbox.post(command)
        self.events.emit(CommandTaken(name, self.state, self.rig.now()))
        return True, "accepted"

    async def estop(self) -> tuple[bool, str]:
        """Stop the arm now, from any state; the cell ends in ``stopped`` and moves no more
        (in ``fault`` if the arm could not be told to stop)."""
        t, state = self.rig.now(), self.state
        error = await self._stop_now(Ending.ESTOPPED, Command.ESTOP)
        self.events.emit(CommandTaken(Command.ESTOP, state, t))
        if error is not None:
            return False, f"emergency stop: the arm's stop failed ({error}); the cell is in fault"
        return True, "emergency stop: arm stopped"

    async def interrupt(self, signal_name: str) -> None:
        """A signal (SIGINT, SIGTERM): the same stop as an e-stop, journaled as an interruption."""
        t, state = self.rig.now(), self.state
        await self._stop_now(Ending.INTERRUPTED, INTERRUPT_TRIGGER)
        self.events.emit(Interrupted(signal_name, state, t))

    async def _stop_now(self, ending: Ending, trigger: str) -> Exception | None:
        """Command the arm's stop, cancel the running skill (it runs no further step), wait for it
        to unwind, enter ``stopped``. A second call sends the stop again and changes nothing else."""
        first = self._halt is None
        self._halt = self._halt or ending
        run = self._run
        if run is not None:
            run.cancel()  # a request only: delivered at the skill's next await, after the stop below
        error = await self.rig.stop_arm(STOP_TIMEOUT_S)
        if not first:
            await self._halted.wait()
            return error
        try:
            if run is not None and not await run.finished(STOP_SETTLE_S):
                log.warning("%s: %s still unwinding after an e-stop", self.cell_id, run.skill.name)
            async with self._lock:
                if error is not None:  # the arm may still move: that is a fault, not a stop
                    self._halt = Ending.FAULT
                    self.events.emit(
                        FaultRaised(f"arm stop failed: {error}", type(error).__name__, self.rig.now())
                    )
                    await self.model.trigger(FAULT_TRIGGER)
                elif self.state != State.STOPPED:
                    await self.model.trigger(trigger)
        finally:
            if self.start_gate is not None:
                self.start_gate.set()
            self._halted.set()
        return error
