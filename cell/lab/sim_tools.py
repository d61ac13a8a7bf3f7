"""The sim-only tools of the ``cell`` command: scene pictures, detection on a sim scene, grasp
coverage of seeded piles, the world, perception and motion benchmarks, the pick demo, recordings
of a sim camera and the grasp dataset. Like the scenario runner, this module may reach the
simulator (``drivers.sim``), lazily.
"""

from __future__ import annotations

import argparse
import asyncio
import json
from pathlib import Path
from typing import Any

from cell.config import CellConfig, load_config
from cell.hand import config_hand
from cell.hardware import build_drivers, connected
from core.errors import ConfigError


def _sim_parts(config: CellConfig, gui: bool = False) -> tuple[Any, Any]:
    """The sim world and camera of a simulated cell, or a ConfigError naming what is missing.

    ``gui`` opens PyBullet's window instead of DIRECT mode (needs a display).
    """
    from drivers.sim import SimKinectCamera, SimWorld  # sim tools only

    if gui:
        config = config.with_world(gui=True)
    drivers = build_drivers(config)
    if not isinstance(drivers.world, SimWorld):
        raise ConfigError(
            config.path, "world.driver", "this command needs a simulated cell (driver: sim_world)"
        )
    if not isinstance(drivers.camera, SimKinectCamera):
        raise ConfigError(
            config.path, "camera.driver", "this command needs the sim camera (driver: sim_kinect)"
        )
    return drivers, drivers.world


def cmd_world_show(args: argparse.Namespace) -> int:
    from cell.lab.world_tools import scene_picture

    config = load_config(args.config)
    drivers, world = _sim_parts(config, args.gui)

    async def run() -> None:
        async with connected(drivers):
            record = await scene_picture(world, drivers.camera, args.seed, Path(args.out))
            print(
                f"{args.out}: seed {args.seed}, {record.kind} scene of {len(record.objects)} objects "
                f"({', '.join(o.name for o in record.objects)})"
            )

    asyncio.run(run())
    return 0


def cmd_bench_world(args: argparse.Namespace) -> int:
    from cell.lab.world_tools import bench_world

    config = load_config(args.config)
    drivers, world = _sim_parts(config)

    async def run() -> dict[str, Any]:
        async with connected(drivers):
            return await bench_world(world, drivers.camera, args.repeats)

    result = {"benchmark": "world", "config": str(config.path), **asyncio.run(run())}
    if args.json:
        print(json.dumps(result))
    else:
        print(json.dumps(result, indent=2))
    return 0


async def _empty_bin_background(world: Any, camera: Any, config: CellConfig, frames: int = 3) -> Any:
    """Background model from ``frames`` captures of the empty sim cell."""
    from perception.background import make_background

    world.rebuild()
    return make_background([await camera.capture() for _ in range(frames)], config.perception.background)


def cmd_detect(args: argparse.Namespace) -> int:
    import cv2

    from drivers.sim import generate_scene
    from perception.pipeline import GraspDetector
    from perception.report import detection_json
    from perception.viz import annotate

    config = load_config(args.config)
    drivers, world = _sim_parts(config, args.gui)
    out = Path(args.out)
    params = config.perception.model_copy(update={"detector": args.detector or config.perception.detector})

    async def run() -> None:
        async with connected(drivers):
            drivers.camera.reseed(args.seed)
            background = await _empty_bin_background(world, drivers.camera, config)
            detector = GraspDetector(params, background, config_hand(config), config.layout.pick_bin)
            generate_scene(world, args.seed, count=args.objects)
            frame = await drivers.camera.capture()
            if args.compare:
                from cell.lab.detector_tools import compare_detectors

                compare_detectors(config, background, frame, out)
                return
            detection = detector.detect(frame)
            out.parent.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(out), annotate(frame, detection))
            out.with_suffix(".json").write_text(json.dumps(detection_json(detection), indent=2))
            best = f"best {detection.grasps[0].rect.source} grasp" if detection.grasps else detection.reason
            print(
                f"{out}: {len(detection.regions)} regions, {len(detection.grasps)} valid grasps, "
                f"{len(detection.rejected)} rejected; {best}; grasps in {out.with_suffix('.json')}"
            )

    asyncio.run(run())
    return 0


def cmd_coverage(args: argparse.Namespace) -> int:
    """Share of visible objects of seeded piles that get a validated grasp on them (sim truth)."""
    from cell.lab.coverage import PickPlanner, coverage_summary, pile_coverage

    config = load_config(args.config)
    drivers, world = _sim_parts(config)
    first, _, last = args.seeds.partition(":")
    try:
        seeds = range(int(first), int(last)) if last else range(int(first))
    except ValueError:
        raise ConfigError(Path("--seeds"), "", f"expected N or FIRST:END, got {args.seeds!r}") from None

    async def run() -> list[Any]:
        async with connected(drivers):
            planner = PickPlanner(config, drivers.arm.model.T_world_base)
            return await pile_coverage(world, drivers.camera, config, planner, seeds, args.objects)

    rows = asyncio.run(run())
    summary = {"config": str(config.path), "seeds": [seeds.start, seeds.stop], **coverage_summary(rows)}
    if args.json:
        print(json.dumps(summary))
        return 0
    share = 100 * summary["fraction"]
    print(f"covered {summary['covered']}/{summary['visible']} visible objects ({share:.1f} %)")
    for miss in summary["misses"]:
        reasons = ", ".join(f"{k} {v}" for k, v in miss["rejected"].items()) or "no candidate validated"
        print(f"  seed {miss['seed']:3d}  {miss['object']:20s} {miss['visible_px']:5d} px  {reasons}")
    return 0


def cmd_record(args: argparse.Namespace) -> int:
    """Record frames of a config's camera; a sim cell records ``--empty`` frames of the empty bin,
    then frames of the seeded scene (so a replay can calibrate and then perceive)."""
    from drivers.real.replay import write_frame, write_manifest

    config = load_config(args.config)
    drivers = build_drivers(config)
    out = Path(args.out)
    if (out / "frames").exists():
        raise ConfigError(out, "", "already holds a recording; choose an empty folder")

    async def run() -> int:
        async with connected(drivers):
            count = 0
            world = drivers.world
            if world is not None:
                from drivers.sim import SimWorld, generate_scene

                assert isinstance(world, SimWorld)
                world.rebuild()
                for _ in range(args.empty):
                    write_frame(out, count, await drivers.camera.capture())
                    count += 1
                generate_scene(world, args.seed, count=args.objects)
            for _ in range(args.frames):
                write_frame(out, count, await drivers.camera.capture())
                count += 1
            write_manifest(out, count, config.drivers["camera"].driver, str(config.path))
            return count

    count = asyncio.run(run())
    print(f"{out}: {count} frames from {config.drivers['camera'].driver} (replay with driver: replay)")
    return 0


def cmd_dataset(args: argparse.Namespace) -> int:
    from rich.progress import Progress

    from cell.lab.grasp_dataset import DatasetConfig, generate

    config = load_config(args.config)
    drivers, world = _sim_parts(config)
    dataset = DatasetConfig(
        scenes={"train": args.train, "val": args.val, "test": args.test},
        per_scene=args.per_scene,
        grip_force_n=config.controller.grip_force_n,
        seed=args.seed,
    )
    hand = config_hand(config)

    async def run() -> dict[str, Any]:
        await world.setup()
        await drivers.camera.setup()
        try:
            with Progress() as bar:
                tasks = {k: bar.add_task(f"{k} scenes", total=n) for k, n in dataset.scenes.items()}
                return await generate(
                    world,
                    drivers.camera,
                    hand,
                    config.perception,
                    config.layout.pick_bin,
                    dataset,
                    Path(args.out),
                    lambda split, done, total: bar.update(tasks[split], completed=done),
                )
        finally:
            await drivers.camera.shutdown()
            await world.shutdown()

    summary = asyncio.run(run())
    for split, row in summary["splits"].items():
        print(
            f"{split}: {row['samples']} trials from {row['scenes']} scenes, {row['positive_rate']:.2f} held"
        )
    print(f"dataset in {args.out} (train the scorer with: cell train --data {args.out})")
    return 0


def cmd_bench_perception(args: argparse.Namespace) -> int:
    import cv2

    from cell.camera_view import pick_bin_roi
    from drivers.sim import generate_scene
    from drivers.sim.scene import SceneKind
    from perception.bench import bench_perception
    from perception.pipeline import GraspDetector

    cv2.setNumThreads(1)  # the target is one core; NumPy here runs single-threaded
    config = load_config(args.config)
    drivers, world = _sim_parts(config)
    counts: dict[int, SceneKind] = {1: "single", 4: "pile", 8: "pile", 16: "pile", 40: "packed"}

    async def frames() -> tuple[Any, dict[int, list[Any]]]:
        async with connected(drivers):
            background = await _empty_bin_background(world, drivers.camera, config)
            by_count: dict[int, list[Any]] = {}
            for count, kind in counts.items():
                by_count[count] = []
                for seed in range(args.scenes):
                    generate_scene(world, seed, kind, count)
                    by_count[count].append(await drivers.camera.capture())
            return background, by_count

    background, by_count = asyncio.run(frames())
    params = config.perception
    if args.scorer:
        params = params.model_copy(update={"scorer": args.scorer})
    if args.detector:
        params = params.model_copy(update={"detector": args.detector})
    detector = GraspDetector(params, background, config_hand(config), config.layout.pick_bin)
    detector.roi = pick_bin_roi(config.layout, by_count[min(by_count)][0])  # as calibration sets it
    result = {
        "benchmark": "perception",
        "config": str(config.path),
        "scorer": params.scorer if params.detector == "analytic" else f"the {params.detector} network's own",
        "detector": params.detector,
        "threads": "1 (NumPy/OpenCV/torch calls on the calling thread)",
        "allocator": "glibc defaults" if args.default_allocator else "keeps freed memory (cell/allocator.py)",
        "roi": "the pick bin's image area, as the controller's calibration sets it",
        **bench_perception(by_count, detector, args.repeats),
    }
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0


def _demo_parts(config: CellConfig, gui: bool = False) -> tuple[Any, Any]:
    """Drivers and a PickDemo for a simulated cell with arm and gripper."""
    from cell.lab.pick_demo import PickDemo
    from drivers.sim.arm import SimArm

    drivers, world = _sim_parts(config, gui)
    if not isinstance(drivers.arm, SimArm) or drivers.gripper is None:
        raise ConfigError(config.path, "arm.driver", "this command needs the sim arm and gripper")
    force = float(getattr(drivers.gripper.params, "force_n", 40.0))
    return drivers, lambda: PickDemo(world, drivers.arm, drivers.gripper, config.layout, config.motion, force)


def cmd_motion_demo(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    drivers, make_demo = _demo_parts(config, args.gui)
    b = config.layout.pick_bin

    async def run() -> Any:
        async with connected(drivers):
            return await make_demo().pick(b.center[0] + args.dx, b.center[1] + args.dy, args.yaw)

    result = asyncio.run(run())
    print(
        f"{config.cell_id}: 5 cm box at ({result.position[0]:.3f}, {result.position[1]:.3f}) m, "
        f"yaw {args.yaw:.2f} rad -> {result.location}; plan {1000 * result.plan_wall_s:.0f} ms wall"
    )
    for name, seconds in result.phases:
        print(f"  {name:<9} {seconds:6.2f} s (sim)")
    print(f"  {'total':<9} {result.cycle_sim_s:6.2f} s (sim; the open runs beside the pre-grasp move)")
    return 0 if result.location == "place_bin" else 1


# Box poses for the cycle benchmark: offsets from the pick bin's centre [m] and yaw [rad]; the
# first is picked from observe, the others each from the release before it.
CYCLE_POSES = (
    (0.04, -0.03, 0.3),
    (-0.05, 0.04, -0.6),
    (0.0, 0.0, 1.2),
    (0.08, 0.05, -1.3),
    (-0.08, -0.05, 0.7),
    (0.02, 0.06, -0.2),
    (-0.03, -0.06, 1.5),
)


async def steady_cycles(demo: Any, centre: tuple[float, float], speed_scale: float) -> dict[str, Any]:
    """Picks of a box one after the other, the arm going from each release straight to the next
    pre-grasp (as the cell does when it knows its next grasp): the median cycle (release to
    release) beside its lower bound, and the first pick from observe with its retreat."""
    import statistics

    from core import StepName
    from motion.bound import path_of, time_optimal_s

    kin = demo.kin
    dx, dy, yaw = CYCLE_POSES[0]
    first = await demo.pick(centre[0] + dx, centre[1] + dy, yaw, rebuild=True, retreat=False)
    rows = []
    for dx, dy, yaw in CYCLE_POSES[1:]:
        pick = await demo.pick(centre[0] + dx, centre[1] + dy, yaw, rebuild=False, retreat=False)
        phases = dict(pick.phases)
        trajectories = {s.name: s.trajectory for s in pick.plan.steps if s.trajectory is not None}
        to_grasp = path_of([trajectories[StepName.PREGRASP], trajectories[StepName.APPROACH]])
        to_place = path_of([trajectories[StepName.LIFT], trajectories[StepName.TRANSFER]])
        bound = (
            time_optimal_s(to_grasp, kin.limits, speed_scale)
            + phases[StepName.CLOSE]
            + time_optimal_s(to_place, kin.limits, speed_scale)
            + phases[StepName.RELEASE]
        )
        rows.append((pick, bound))
    cycle = statistics.median(p.cycle_sim_s for p, _ in rows)
    bound = statistics.median(b for _, b in rows)
    retreat = first.plan.step(StepName.RETREAT).trajectory if first.plan is not None else None
    return {
        "plan_ms": round(1000 * statistics.median(p.plan_wall_s for p, _ in rows), 1),
        "pick_cycle_sim_s": round(cycle, 2),
        "lower_bound_sim_s": round(bound, 2),
        "cycle_over_bound": round(cycle / bound, 3),
        "picks_per_hour_motion_only": round(3600 / cycle),
        "phases_sim_s": {
            name: round(statistics.median(dict(p.phases)[name] for p, _ in rows), 2)
            for name, _ in rows[0][0].phases
        },
        "cycles_sim_s": [round(p.cycle_sim_s, 2) for p, _ in rows],
        "first_pick_from_observe_sim_s": round(first.cycle_sim_s, 2),
        "retreat_to_observe_sim_s": round(retreat.duration, 2) if retreat is not None else None,
        "placed": [p.location == "place_bin" for p in [first, *(p for p, _ in rows)]],
    }


def cmd_bench_motion(args: argparse.Namespace) -> int:
    import statistics
    import time

    import numpy as np

    from core.gripper import grasp_frame
    from motion.errors import MotionError
    from motion.ik import solve_grasp, solve_top_down
    from motion.plan import plan_pick
    from motion.trajectory import joint_move

    rows = {}
    for path in args.configs:
        config = load_config(path)
        drivers, make_demo = _demo_parts(config)

        async def run(
            config: CellConfig = config, drivers: Any = drivers, make_demo: Any = make_demo
        ) -> dict[str, Any]:
            async with connected(drivers):
                demo = make_demo()
                b = config.layout.pick_bin
                spec, kin = demo.arm.spec, demo.kin
                ik_ms, traj_ms = [], []
                rng = np.random.default_rng(0)
                for _ in range(args.repeats):
                    x, y = np.asarray(b.center) + rng.uniform(-0.05, 0.05, 2)
                    t0 = time.perf_counter()
                    q, _ = solve_top_down(
                        kin,
                        np.array([x, y, 0.08]),
                        float(rng.uniform(-1.5, 1.5)),
                        np.array(spec.observe),
                        [np.array(spec.home)],
                    )
                    ik_ms.append(1000 * (time.perf_counter() - t0))
                    t0 = time.perf_counter()
                    joint_move(np.array(spec.observe), q, spec.limits, spec.arm_joints, 1 / 120, 0.5)
                    traj_ms.append(1000 * (time.perf_counter() - t0))
                # Tilted grasps (up to the perception default's 25 degrees) over the whole bin floor:
                # IK of the grasp plus the joint trajectory to it, and the whole checked plan.
                tilted_ms, plan_ms, refused = [], [], 0
                place = np.array(
                    [*config.layout.place_bin.center, config.layout.place_bin.floor_thickness + 0.04]
                )
                for _ in range(args.repeats):
                    x, y = np.asarray(b.center) + rng.uniform(-0.3, 0.3, 2) * np.asarray(b.inner_size)
                    T = grasp_frame(
                        np.array([x, y, b.floor_thickness + 0.03]),
                        float(rng.uniform(-1.5, 1.5)),
                        float(np.deg2rad(rng.uniform(-25.0, 25.0))),
                    )
                    t0 = time.perf_counter()
                    try:
                        q, _ = solve_grasp(kin, T, np.array(spec.observe), [np.array(spec.home)])
                        joint_move(np.array(spec.observe), q, spec.limits, spec.arm_joints, 1 / 120, 0.5)
                        tilted_ms.append(1000 * (time.perf_counter() - t0))
                        t0 = time.perf_counter()
                        plan_pick(kin, demo.collision, np.array(spec.observe), T, 0.05, place, config.motion)
                        plan_ms.append(1000 * (time.perf_counter() - t0))
                    except MotionError:
                        refused += 1
                cycles = await steady_cycles(demo, b.center, config.motion.speed_scale)
                return {
                    "ik_ms_p50": round(statistics.median(ik_ms), 2),
                    "trajectory_ms_p50": round(statistics.median(traj_ms), 3),
                    "tilted": {
                        "grasps": args.repeats,
                        "refused": refused,
                        "ik_plus_trajectory_ms_p50": round(statistics.median(tilted_ms), 2)
                        if tilted_ms
                        else None,
                        "plan_pick_ms_p50": round(statistics.median(plan_ms), 1) if plan_ms else None,
                    },
                    **cycles,
                }

        rows[config.cell_id] = asyncio.run(run())
    result = {
        "benchmark": "motion",
        "speed_scale": "from each config's motion section",
        "cycle": "steady state: release to release, the next grasp known at the release (sim s)",
        "lower_bound": "TOPP-RA along the same joint paths at the same velocity and acceleration "
        "limits, no jerk limit, at rest at the grasp and the release, plus the gripper's close and release",
        "cells": rows,
    }
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0
