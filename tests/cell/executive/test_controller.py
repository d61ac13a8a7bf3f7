"""One controller suite over the UR5, Baxter and YuMi (their sim cell configs, fake devices).

Like the driver contract, it is written once against the controller and run for every robot:
clearing, the stop rule, each verification verdict, a planning failure, the commands (pause,
stop, start gate, e-stop) and a driver fault.
"""

from __future__ import annotations

import asyncio
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from cell.events import AttemptEnded, Ending, StateChanged
from cell.executive.controller import CellFault
from cell.metrics import compute_metrics
from core import DriverError
from tests.cell.fakes import ROBOTS, THREE_BOXES, Box, FakeCell, Grip, make_cell, sim_config

EXECUTING = [f"running_executing_{p}" for p in ("approach", "grasp", "lift", "transfer", "place", "retreat")]


def clear(cell: FakeCell, boxes: tuple = THREE_BOXES) -> Ending:
    async def run() -> Ending:
        await cell.start()
        await cell.controller.calibrate()
        cell.bin.boxes = list(boxes)  # objects arrive after the empty-bin background
        return await cell.controller.run_scene(0)

    return asyncio.run(run())


def failures(cell: FakeCell) -> list[str | None]:
    return [a["failure"] for a in cell.records("attempt")]


@pytest.mark.parametrize("robot", ROBOTS)
def test_clears_three_boxes_through_every_state(tmp_path: Path, robot: str) -> None:
    cell = make_cell(tmp_path, robot)
    assert clear(cell) is Ending.CLEARED
    assert cell.bin.boxes == []
    seen = cell.states()
    expected = ["running_capturing", "running_detecting", "running_planning", *EXECUTING]
    assert seen[:2] == ["calibrating", "ready"] and seen[2:11] == expected
    assert seen[11:14] == ["running_capturing", "running_detecting", "running_verifying"]
    assert seen[-3:] == ["running_capturing", "running_detecting", "done"]  # confirmed on a fresh frame
    metrics = compute_metrics(cell.records("attempt") + cell.records("scene_end"))
    assert (metrics.attempts, metrics.successes, metrics.scenes_cleared) == (3, 3, 1)
    (end,) = cell.records("scene_end")
    assert end["how"] == "cleared" and end["cleared"]


@pytest.mark.parametrize("robot", ROBOTS)
def test_three_consecutive_failures_end_the_scene_without_repeating_a_grasp(
    tmp_path: Path, robot: str
) -> None:
    cell = make_cell(tmp_path, robot, grips=[Grip.EMPTY] * 4)
    assert clear(cell) is Ending.GAVE_UP
    attempts = cell.records("attempt")
    assert failures(cell) == ["empty_grasp"] * 3
    assert all(a["recovery"] == ["open_gripper", "retract", "return_to_observe"] for a in attempts)
    assert cell.states()[-1] == "failed"
    grasps = [(np.array(a["grasp"]["position_m"][:2]), a["grasp"]["yaw_rad"]) for a in attempts]
    for i, (pi, yi) in enumerate(grasps):
        for pj, yj in grasps[:i]:
            same_place = np.linalg.norm(pi - pj) < 0.015
            same_angle = abs((yi - yj + np.pi / 2) % np.pi - np.pi / 2) < np.deg2rad(20)
            assert not (same_place and same_angle), "a failed grasp was repeated"


@pytest.mark.parametrize("robot", ROBOTS)
def test_a_slip_while_lifting_is_recovered_and_the_next_attempt_picks(tmp_path: Path, robot: str) -> None:
    cell = make_cell(tmp_path, robot, grips=[Grip.SLIP_IN_LIFT])
    clear(cell)
    assert failures(cell)[:2] == ["slip", None]
    first = cell.records("attempt")[0]
    assert (first["failure"], first["detail"]) == ("slip", "lost the object while lifting")
    assert first["recovery"] == ["open_gripper", "return_to_observe"]
    assert "running_executing_transfer" not in cell.states()[: cell.states().index("running_recovering")]


@pytest.mark.parametrize(
    ("grip", "kind", "detail"),
    [
        (Grip.DROP_IN_TRANSFER, "slip", "dropped during transfer"),
        (Grip.PHANTOM, "not_removed", "the grasped region is still in the bin"),
        (Grip.TWO, "multiple_objects", "2 objects left the bin at once"),
    ],
)
@pytest.mark.parametrize("robot", ROBOTS)
def test_verification_judges_a_pick_from_the_gripper_and_the_next_frame(
    tmp_path: Path, robot: str, grip: Grip, kind: str, detail: str
) -> None:
    cell = make_cell(tmp_path, robot, grips=[grip])
    clear(cell)
    first = cell.records("attempt")[0]
    assert (first["success"], first["failure"], first["detail"]) == (False, kind, detail)
    assert first["recovery"] == []  # found with the arm back at observe: nothing to recover


@pytest.mark.parametrize(
    ("grip", "success", "detail"),
    [
        (Grip.LOSE_OVER_PLACE_BIN, True, "left the fingers over the place bin, before the release"),
        (Grip.DROP_IN_TRANSFER, False, "dropped during transfer"),
    ],
)
@pytest.mark.parametrize("robot", ROBOTS)
def test_where_the_object_left_the_fingers_decides_between_a_pick_and_a_slip(
    tmp_path: Path, robot: str, grip: Grip, success: bool, detail: str
) -> None:
    cell = make_cell(tmp_path, robot, grips=[grip])
    cell.arm.yields = 10  # each motion streams: the grip is read on the way (hold_watch)
    clear(cell)
    first = cell.records("attempt")[0]
    assert (first["success"], first["detail"]) == (success, detail)
    assert first["failure"] == (None if success else "slip")
    assert cell.bin.boxes == []  # the scene goes on to clear the bin either way


@pytest.mark.parametrize("robot", ROBOTS)
def test_a_planning_failure_moves_nothing_and_counts_toward_the_stop_rule(tmp_path: Path, robot: str) -> None:
    config = sim_config(robot)
    unreachable = config.motion.model_copy(update={"pregrasp_height_m": 3.0})  # above every arm's reach
    cell = make_cell(tmp_path, robot, config=dataclasses.replace(config, motion=unreachable))
    assert clear(cell) is Ending.GAVE_UP
    # Refused grasps were never tried: they are rejections with the planner's reason, not
    # failures to avoid, so every attempt plans the frame's grasps afresh and is refused again.
    assert failures(cell) == ["unreachable"] * 3
    for attempt in cell.records("attempt"):
        assert attempt["rejected"]["planner_unreachable"] >= 1
        assert "avoided" not in attempt["rejected"]
    assert cell.arm.executed == [] and cell.gripper.actions == []  # calibration found the arm at observe


@pytest.mark.parametrize("robot", ROBOTS)
def test_stop_ends_the_scene_after_the_current_attempt(tmp_path: Path, robot: str) -> None:
    cell = make_cell(tmp_path, robot)
    replies: list[tuple[bool, str]] = []

    def on_state(event: StateChanged) -> None:
        if event.state == "running_executing_approach" and not replies:
            replies.append((False, "pending"))
            asyncio.ensure_future(cell.controller.command("stop")).add_done_callback(
                lambda f: replies.__setitem__(0, f.result())
            )

    cell.on(StateChanged, on_state)
    assert clear(cell) is Ending.STOPPED
    assert replies == [(True, "accepted")]
    (attempt,) = cell.records("attempt")
    assert attempt["success"]  # the attempt under way was finished and judged
    assert cell.states()[-2:] == ["running_verifying", "stopped"]
    assert len(cell.bin.boxes) == 2


async def gated_scene(cell: FakeCell) -> asyncio.Task[Ending]:
    """A calibrated cell with boxes in its bin, its scene waiting for a start command."""
    await cell.start()
    await cell.controller.calibrate()
    cell.bin.boxes = list(THREE_BOXES)
    cell.controller.start_gate = asyncio.Event()
    return asyncio.create_task(cell.controller.run_scene(0))


def test_a_scene_waits_for_start_and_nothing_moves_before(tmp_path: Path) -> None:
    cell = make_cell(tmp_path)

    async def run() -> tuple[int, str, Ending]:
        scene = await gated_scene(cell)
        await asyncio.sleep(0.2)
        moved, state = len(cell.arm.executed), cell.controller.state
        assert await cell.controller.command("start") == (True, "accepted")
        return moved, state, await scene

    moved, state, ending = asyncio.run(run())
    assert (moved, state, ending) == (0, "ready", Ending.CLEARED)


def test_stop_before_start_ends_the_session_without_a_pick(tmp_path: Path) -> None:
    cell = make_cell(tmp_path)

    async def run() -> Ending:
        scene = await gated_scene(cell)
        await asyncio.sleep(0.05)
        assert await cell.controller.command("stop") == (True, "accepted")
        ending = await scene
        assert await cell.controller.command("start") == (False, "start is not valid in state stopped")
        return ending

    assert asyncio.run(run()) is Ending.STOPPED
    assert cell.arm.executed == [] and cell.records("attempt") == []


@pytest.mark.parametrize("robot", ROBOTS)
def test_pause_holds_still_until_resume_and_then_looks_again(tmp_path: Path, robot: str) -> None:
    cell = make_cell(tmp_path, robot)
    held: dict[str, int] = {}
    commands: list[asyncio.Future[tuple[bool, str]]] = []

    def after_first(event: AttemptEnded) -> None:
        if event.record.index == 1:
            commands.append(asyncio.ensure_future(cell.controller.command("pause")))

    async def operator() -> None:
        while cell.controller.state != "paused":
            await asyncio.sleep(0.005)
        before = (len(cell.arm.executed), len(cell.gripper.actions), cell.camera.seq)
        await asyncio.sleep(0.3)
        after = (len(cell.arm.executed), len(cell.gripper.actions), cell.camera.seq)
        held["moved"] = after[0] - before[0] + after[1] - before[1]
        held["frames"] = after[2] - before[2]
        assert await cell.controller.command("resume") == (True, "accepted")

    cell.on(AttemptEnded, after_first)

    async def run() -> Ending:
        await cell.start()
        await cell.controller.calibrate()
        cell.bin.boxes = list(THREE_BOXES)
        watching = asyncio.create_task(operator())
        ending = await cell.controller.run_scene(0)
        await watching
        return ending

    assert asyncio.run(run()) is Ending.CLEARED
    assert held == {"moved": 0, "frames": 0}
    seen = cell.states()
    after_pause = seen[seen.index("paused") + 1 :]
    assert after_pause[:2] == ["running_capturing", "running_detecting"]  # a fresh frame after resume


def test_invalid_commands_are_refused_and_change_nothing(tmp_path: Path) -> None:
    cell = make_cell(tmp_path)

    async def run() -> list[tuple[bool, str]]:
        await cell.start()
        await cell.controller.calibrate()
        return [
            await cell.controller.command("resume"),
            await cell.controller.command("pause"),
            await cell.controller.command("jump"),
            await cell.controller.command("start"),
        ]

    assert asyncio.run(run()) == [
        (False, "resume is not valid in state ready"),
        (False, "pause is not valid in state ready"),
        (False, "unknown command 'jump'"),
        (False, "this session starts its scenes itself"),
    ]
    assert cell.controller.state == "ready"
    assert cell.records("command") == []


@pytest.mark.parametrize("robot", ROBOTS)
def test_estop_mid_motion_stops_the_arm_and_nothing_moves_after(tmp_path: Path, robot: str) -> None:
    cell = make_cell(tmp_path, robot)
    commands: list[asyncio.Future[tuple[bool, str]]] = []

    async def run() -> Ending:
        await cell.start()
        await cell.controller.calibrate()
        cell.bin.boxes = list(THREE_BOXES)

        async def on_execute(n: int) -> None:
            if n == 1:  # the approach of the first pick: the e-stop arrives mid-motion
                commands.append(asyncio.ensure_future(cell.controller.command("estop")))
                await asyncio.sleep(0.01)

        cell.arm.before_execute = on_execute
        return await cell.controller.run_scene(0)

    assert asyncio.run(run()) is Ending.ESTOPPED
    assert cell.controller.state == "stopped" and cell.states()[-1] == "stopped"
    assert cell.arm.stops >= 1
    assert len(cell.arm.executed) == 1  # the pregrasp ran; the interrupted approach never did
    assert cell.gripper.actions == ["open"]
    (end,) = cell.records("scene_end")
    assert end["how"] == "estopped"


def test_an_estop_reaches_the_arm_before_the_cancelled_motion_runs_again(tmp_path: Path) -> None:
    cell = make_cell(tmp_path)
    commands: list[asyncio.Future[tuple[bool, str]]] = []

    async def run() -> Ending:
        await cell.start()
        await cell.controller.calibrate()
        cell.bin.boxes = list(THREE_BOXES)
        cell.arm.yields = 50  # each motion streams for 50 turns of the event loop

        async def estop_as_the_pregrasp_starts(n: int) -> None:
            if n == 0:  # the e-stop arrives while this motion streams
                commands.append(asyncio.ensure_future(cell.controller.command("estop")))

        cell.arm.before_execute = estop_as_the_pregrasp_starts
        return await cell.controller.run_scene(0)

    assert asyncio.run(run()) is Ending.ESTOPPED
    log = cell.arm.log
    assert "stop" in log and "cancelled" in log
    assert log.index("stop") < log.index("cancelled")  # the stop first, then the skill unwinds
    assert "move" not in log[log.index("stop") :]  # and nothing moves after the stop
    assert commands[0].result() == (True, "emergency stop: arm stopped")


@pytest.mark.parametrize("robot", ROBOTS)
def test_a_driver_failure_puts_the_cell_in_fault_with_the_arm_stopped(tmp_path: Path, robot: str) -> None:
    cell = make_cell(tmp_path, robot)

    async def on_execute(n: int) -> None:
        if n == 1:
            raise DriverError("fake_arm", "connection lost")

    cell.arm.before_execute = on_execute
    with pytest.raises(CellFault, match="connection lost"):
        clear(cell)
    assert cell.controller.state == "fault"
    assert cell.arm.stops >= 1
    (fault,) = cell.records("fault")
    assert "connection lost" in fault["error"] and fault["type"] == "DriverError"


@pytest.mark.parametrize("robot", ROBOTS)
def test_after_a_failure_the_ladder_tries_the_other_objects_then_climbs_on_the_failed_one(
    tmp_path: Path, robot: str
) -> None:
    """The escalation ladder with the failure memory: a failed grasp stays remembered on its box
    (the fake bin's depth there does not change), so the next attempts go to the boxes without
    failures; the failed box comes back only on a higher rung (another generator or kind, then a
    push, which moves nothing in the fake bin), never with the grasp that failed."""
    cell = make_cell(tmp_path, robot, grips=[Grip.EMPTY])
    ending = clear(cell)
    attempts = cell.records("attempt")
    assert failures(cell)[:3] == ["empty_grasp", None, None]
    assert [a["rung"] for a in attempts[:3]] == ["grasp"] * 3
    first = attempts[0]["grasp"]
    failed_at = np.array(first["position_m"][:2])
    others = [np.array(a["grasp"]["position_m"][:2]) for a in attempts[1:3]]
    assert all(np.linalg.norm(xy - failed_at) > 0.03 for xy in others)  # the other two boxes first
    for a in attempts[3:]:
        assert a["rung"] in ("grasp_other", "push", "")  # "": nothing left to do on any rung
        if a["grasp"] is not None:
            same_place = np.linalg.norm(np.array(a["grasp"]["position_m"][:2]) - failed_at) < 0.015
            same_angle = (
                abs((a["grasp"]["yaw_rad"] - first["yaw_rad"] + np.pi / 2) % np.pi - np.pi / 2) < 0.35
            )
            assert not (same_place and same_angle), "the failed grasp was repeated"
    if ending is Ending.GAVE_UP:
        assert all(f is not None for f in failures(cell)[-3:])  # three failed actions in a row
    else:
        assert ending is Ending.CLEARED and cell.bin.boxes == []


def test_a_push_whose_way_in_is_blocked_skips_its_stroke_and_rises_without_a_fault(tmp_path: Path) -> None:
    """The hand meets what depth did not show on its way down to a push's start (here the arm
    stops halfway down, like the sim's drags onto a box stacked higher than the frame said): the
    stroke from the planned start is not sent (the arm would refuse it and the cell fault), the
    hand rises from where it stands and the push is judged like any other. The UR5's fake cell:
    there the box a grasp failed on is pushed later (Baxter and YuMi grasp it again instead)."""
    cell = make_cell(tmp_path, "ur5", grips=[Grip.EMPTY])
    arm = cell.arm
    execute = arm.execute
    blocked: list[int] = []  # trajectories run in each push before the stroke would have been
    short: list[float] = []  # how far the arm stopped from the push's start [rad]

    async def stopping_short(trajectory):  # type: ignore[no-untyped-def]
        result = await execute(trajectory)
        if cell.controller.state == "running_pushing":
            blocked.append(len(arm.executed))
            if len(blocked) == 2:  # the way in of the first push (pre-grasp, then down): halfway
                arm.q = trajectory.positions[len(trajectory.positions) // 2].copy()
                short.append(float(np.abs(arm.q - trajectory.positions[-1]).max()))
        return result

    arm.execute = stopping_short  # type: ignore[method-assign]
    clear(cell)
    pushes = [a for a in cell.records("attempt") if a["action"] == "push"]
    assert pushes and cell.controller.state != "fault" and not cell.records("fault")
    first = pushes[0]
    assert short[0] > 0.01 and first["push"]["start_error_rad"] == pytest.approx(short[0], abs=1e-4)
    assert "end_error_rad" not in first["push"]
    assert "push" not in first["phases"] and first["phases"]["lift"] > 0.0  # no stroke, a rise


@pytest.mark.parametrize(
    ("in_a_row", "actions"),
    [(None, ["push"] * 7), (100, ["push"] * 8 + ["grasp"] * 3)],
    ids=["default", "off"],
)
def test_pushes_that_leave_nothing_to_grasp_count_toward_the_stop_rule_after_max_pushes_in_a_row(
    tmp_path: Path, in_a_row: int | None, actions: list[str]
) -> None:
    """The nudge loop: a box wider than the UR5's stroke every way (no grasp validates) moves
    under each push (it lies 15 mm to one side after odd pushes, to the other after even ones), so
    every push succeeds and the memory keeps nothing. The first ``max_pushes_in_a_row`` (4) pushes
    without a grasp between them are progress; the stop rule counts each one after as a failed
    action, so the scene ends after 4 + 3 pushes. Without the rule (a bound of 100), the scene's
    bound (``max_pushes_per_scene``, 8) stops the pushing and three frames with no action follow."""
    settings = {} if in_a_row is None else {"max_pushes_in_a_row": in_a_row}
    cell = make_cell(tmp_path, "ur5", **settings)
    pushes_begun: list[StateChanged] = []
    cell.on(StateChanged, lambda e: pushes_begun.append(e) if e.state == "running_pushing" else None)
    execute = cell.arm.execute

    async def moving_the_box(trajectory):  # type: ignore[no-untyped-def]
        result = await execute(trajectory)
        if cell.controller.state == "running_pushing" and cell.bin.boxes:
            side = 0.015 if len(pushes_begun) % 2 else -0.015
            cell.bin.boxes[0] = dataclasses.replace(cell.bin.boxes[0], dx=side)
        return result

    cell.arm.execute = moving_the_box  # type: ignore[method-assign]
    assert clear(cell, (Box(0.0, 0.0, 0.11, 0.11, 0.03),)) is Ending.GAVE_UP
    attempts = cell.records("attempt")
    assert [a["action"] for a in attempts] == actions
    pushes = [a for a in attempts if a["action"] == "push"]
    assert all(a["success"] for a in pushes)  # every push moved the box
    assert [a["push"]["in_a_row"] for a in pushes] == list(range(1, len(pushes) + 1))
    frames = attempts[len(pushes) :]  # the frames with no action after the scene's bound
    assert [a["failure"] for a in frames] == ["no_feasible_grasp"] * len(frames)


@pytest.mark.parametrize("robot", ROBOTS)
def test_grasps_refused_from_where_the_arm_stands_are_planned_again_from_observe(
    tmp_path: Path, robot: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The arm stands away from observe (as at a release whose retreat was skipped) and the planner
    refuses every grasp from there (a stand-in for a pre-grasp move that sweeps a finger through
    the place bin's wall): the arm moves to observe, checked, and the same frame's grasps are
    planned again from there, before a push and without a failure."""
    from cell.executive.skills import ladder
    from core import FailureKind

    cell = make_cell(tmp_path, robot)
    observe = np.array(cell.arm.spec.observe)
    real_plan_first = ladder.plan_first

    async def refused_away_from_observe(rig, grasps, place, perceived=None, lookahead=None):  # type: ignore[no-untyped-def]
        q = (await rig.arm.joint_state()).position
        if np.abs(q - observe).max() > 1e-3:
            return None, None, [(FailureKind.PLAN_COLLISION, "refused from here") for _ in grasps]
        return await real_plan_first(rig, grasps, place, perceived, lookahead)

    monkeypatch.setattr(ladder, "plan_first", refused_away_from_observe)
    away = observe + np.array([0.25, *[0.0] * (len(observe) - 1)])

    async def run() -> Ending:
        await cell.start()
        await cell.controller.calibrate()
        cell.arm.q = away.copy()
        cell.bin.boxes = [THREE_BOXES[0]]
        return await cell.controller.run_scene(0)

    assert asyncio.run(run()) is Ending.CLEARED
    first = cell.records("attempt")[0]
    assert (first["action"], first["success"]) == ("grasp", True)
    assert first["rejected"]["planner_plan_collision"] >= 1  # the refusals from where it stood count
    assert first["phases"]["to_observe"] > 0  # the move to observe is the attempt's
    to_observe = cell.arm.executed[0]
    assert np.abs(to_observe.positions[0] - away).max() < 1e-9
    assert np.abs(to_observe.positions[-1] - observe).max() < 1e-9


def test_grasps_refused_at_observe_fail_the_attempt_without_a_move(tmp_path: Path) -> None:
    """At observe already there is nowhere better to plan from: the refusal is the failure."""
    config = sim_config("ur5")
    unreachable = config.motion.model_copy(update={"pregrasp_height_m": 3.0})
    cell = make_cell(tmp_path, "ur5", config=dataclasses.replace(config, motion=unreachable))
    assert clear(cell) is Ending.GAVE_UP
    assert cell.arm.executed == []


@pytest.mark.parametrize("robot", ROBOTS)
def test_an_arm_a_hair_past_a_joint_limit_still_moves_to_observe(tmp_path: Path, robot: str) -> None:
    """A stop at a limit can leave a joint a hair past it (YuMi clutter8 seed 1002 faulted on
    "segment 'to_observe': yumi_joint_1_r position -2.84 exceeds -2.84"): moves start from the
    joints clipped to the limits."""
    cell = make_cell(tmp_path, robot)
    limits = cell.controller.rig.kin.limits
    past = np.array(cell.arm.spec.observe, dtype=float)
    past[0] = limits.lower[0] - 1e-4

    async def run() -> None:
        await cell.start()
        cell.arm.q = past.copy()
        await cell.controller.rig.move_to_observe()

    asyncio.run(run())
    (move,) = cell.arm.executed
    assert move.positions[0][0] == pytest.approx(limits.lower[0])
    assert np.abs(cell.arm.q - np.array(cell.arm.spec.observe)).max() < 1e-9
