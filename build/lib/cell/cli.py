"""The ``cell`` command line.

User mistakes (bad configs, missing files, unknown drivers) print one line naming the problem and
exit 2, never a traceback. Sim-only tools import the sim backend lazily, so the controller's own
commands never load it.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from cell.commands import (
    cmd_bench_bus,
    cmd_bench_cycle,
    cmd_cmd,
    cmd_diagram,
    cmd_monitor,
    cmd_report,
    cmd_run,
    cmd_scenario,
)
from cell.config import CellConfig, load_config
from cell.hardware import build_drivers, connected
from drivers.errors import CellError, ConfigError

EXIT_USER_ERROR = 2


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


def cmd_check(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    print(yaml.safe_dump(config.resolved(), sort_keys=False), end="")
    print(f"# {config.path}: valid", file=sys.stderr)
    return 0


def cmd_world_show(args: argparse.Namespace) -> int:
    from drivers.sim.tools import scene_picture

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
    from drivers.sim.tools import bench_world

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

    async def run() -> None:
        async with connected(drivers):
            drivers.camera.reseed(args.seed)
            detector = GraspDetector(
                config.perception, await _empty_bin_background(world, drivers.camera, config)
            )
            generate_scene(world, args.seed, count=args.objects)
            frame = await drivers.camera.capture()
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


def cmd_doctor(args: argparse.Namespace) -> int:
    from rich.console import Console

    from cell.doctor import examine, print_reports

    config = load_config(args.config)
    reports = asyncio.run(examine(config, args.timeout))
    if args.json:
        print(json.dumps([r.__dict__ for r in reports]))
    else:
        print_reports(config, reports, Console(highlight=False))
    return 0 if all(r.ok for r in reports) else 1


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

    from drivers.sim.grasp_dataset import DatasetConfig, generate
    from motion.robots import robot_spec

    config = load_config(args.config)
    drivers, world = _sim_parts(config)
    dataset = DatasetConfig(
        scenes={"train": args.train, "val": args.val, "test": args.test},
        per_scene=args.per_scene,
        grip_force_n=config.controller.grip_force_n,
        seed=args.seed,
    )
    arm = config.drivers.get("arm")
    gripper = robot_spec(getattr(arm.params, "robot", "ur5") if arm else "ur5").gripper

    async def run() -> dict[str, Any]:
        await world.setup()
        await drivers.camera.setup()
        try:
            with Progress() as bar:
                tasks = {k: bar.add_task(f"{k} scenes", total=n) for k, n in dataset.scenes.items()}
                return await generate(
                    world,
                    drivers.camera,
                    gripper,
                    config.perception,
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


def cmd_train(args: argparse.Namespace) -> int:
    from rich.progress import Progress

    from perception.train import train

    with Progress() as bar:
        task = bar.add_task("epochs", total=args.epochs)

        def on_epoch(epoch: int, row: dict[str, float]) -> None:
            bar.update(task, completed=epoch, description=f"epoch {epoch}: val {row['val_acc']:.3f}")

        card = train(Path(args.data), Path(args.out), args.seed, args.epochs, on_epoch, args.extras)
    print(
        f"{args.out}: val accuracy {card['val_accuracy']:.3f}, test accuracy {card['test_accuracy']:.3f} "
        f"(unseen objects); top-ranked precision cnn {card['test_top_ranked_precision']['cnn']:.3f} vs "
        f"heuristic {card['test_top_ranked_precision']['heuristic']:.3f}; card and curves beside it"
    )
    return 0


def cmd_bench_perception(args: argparse.Namespace) -> int:
    import cv2

    from drivers.sim import generate_scene
    from drivers.sim.scene import SceneKind
    from perception.bench import bench_perception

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
    result = {
        "benchmark": "perception",
        "config": str(config.path),
        "scorer": params.scorer,
        "threads": "1 (NumPy/OpenCV/torch calls on the calling thread)",
        **bench_perception(by_count, params, background, args.repeats),
    }
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0


def _demo_parts(config: CellConfig, gui: bool = False) -> tuple[Any, Any]:
    """Drivers and a PickDemo for a simulated cell with arm and gripper."""
    from drivers.sim.arm import SimArm
    from drivers.sim.pick_demo import PickDemo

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
    print(f"  {'total':<9} {sum(s for _, s in result.phases):6.2f} s (sim)")
    return 0 if result.location == "place_bin" else 1


def cmd_bench_motion(args: argparse.Namespace) -> int:
    import statistics
    import time

    import numpy as np

    from motion.ik import solve_top_down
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
                cycle = await demo.pick(b.center[0], b.center[1], 0.3)
                return {
                    "ik_ms_p50": round(statistics.median(ik_ms), 2),
                    "trajectory_ms_p50": round(statistics.median(traj_ms), 3),
                    "plan_ms": round(1000 * cycle.plan_wall_s, 1),
                    "pick_cycle_sim_s": round(sum(s for _, s in cycle.phases), 2),
                    "picks_per_hour_motion_only": round(3600 / sum(s for _, s in cycle.phases)),
                    "phases_sim_s": {n: round(s, 2) for n, s in cycle.phases},
                    "placed": cycle.location == "place_bin",
                }

        rows[config.cell_id] = asyncio.run(run())
    result = {"benchmark": "motion", "speed_scale": "from each config's motion section", "cells": rows}
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0


def _robot_configs(parser: argparse.ArgumentParser) -> None:
    """CONFIGS..., defaulting to the three robots' sim cells."""
    default = [Path(f"configs/{r}_sim.yaml") for r in ("ur5", "baxter", "yumi")]
    parser.add_argument("configs", type=Path, nargs="*", default=default)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cell", description="pickcell: pick-and-place cell controller")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="-v for INFO, -vv for DEBUG logs")
    sub = parser.add_subparsers(dest="command", required=True)

    check = sub.add_parser("check", help="validate a cell config and print it resolved")
    check.add_argument("config", type=Path)
    check.set_defaults(func=cmd_check)

    world = sub.add_parser("world", help="simulated world tools").add_subparsers(
        dest="world_command", required=True
    )
    show = world.add_parser("show", help="write RGB | depth | segmentation of a seeded scene")
    show.add_argument("config", type=Path)
    show.add_argument("--seed", type=int, default=0)
    show.add_argument("--out", type=Path, default=Path("scene.png"))
    show.add_argument("--gui", action="store_true", help="PyBullet window (needs a display)")
    show.set_defaults(func=cmd_world_show)

    bench = sub.add_parser("bench", help="benchmarks (print JSON)").add_subparsers(
        dest="bench_command", required=True
    )
    bench_world = bench.add_parser("world", help="scene generation, settling and camera capture times")
    bench_world.add_argument("config", type=Path, nargs="?", default=Path("configs/ur5_sim.yaml"))
    bench_world.add_argument("--repeats", type=int, default=5)
    bench_world.add_argument("--json", action="store_true", help="one JSON line")
    bench_world.set_defaults(func=cmd_bench_world)
    bench_perc = bench.add_parser("perception", help="frame-to-ranked-grasps latency by object count")
    bench_perc.add_argument("config", type=Path, nargs="?", default=Path("configs/ur5_sim.yaml"))
    bench_perc.add_argument("--scenes", type=int, default=4, help="seeded scenes per object count")
    bench_perc.add_argument("--repeats", type=int, default=5, help="detections per frame")
    bench_perc.add_argument("--json", action="store_true", help="one JSON line")
    bench_perc.add_argument("--scorer", choices=["heuristic", "random", "cnn", "cnn+heuristic"], default=None)
    bench_perc.set_defaults(func=cmd_bench_perception)

    bench_motion = bench.add_parser("motion", help="IK and trajectory times, pick-cycle duration per robot")
    _robot_configs(bench_motion)
    bench_motion.add_argument("--repeats", type=int, default=20)
    bench_motion.add_argument("--json", action="store_true", help="one JSON line")
    bench_motion.set_defaults(func=cmd_bench_motion)

    motion = sub.add_parser("motion", help="motion tools").add_subparsers(
        dest="motion_command", required=True
    )
    demo = motion.add_parser("demo", help="pick a 5 cm box at a known pose and place it; print phase timings")
    demo.add_argument("config", type=Path)
    demo.add_argument("--dx", type=float, default=0.0, help="box offset from the bin centre [m]")
    demo.add_argument("--dy", type=float, default=0.0)
    demo.add_argument("--yaw", type=float, default=0.3, help="box yaw [rad]")
    demo.add_argument("--gui", action="store_true", help="PyBullet window (needs a display)")
    demo.set_defaults(func=cmd_motion_demo)

    run = sub.add_parser("run", help="clear the bin: calibrate, then pick until empty or three failures")
    run.add_argument("config", type=Path)
    run.add_argument("--scenes", type=int, default=1, help="sim: scenes to generate and clear")
    run.add_argument("--seed", type=int, default=None, help="sim: seed of the first scene (config default)")
    run.add_argument("--objects", type=int, default=None, help="sim: objects per scene (config default)")
    run.add_argument("--gui", action="store_true", help="PyBullet window (needs a display)")
    run.add_argument("--realtime", action="store_true", help="pace the sim to the wall clock")
    run.add_argument("--wait-start", action="store_true", help="wait for a start command over Zenoh")
    run.set_defaults(func=cmd_run)

    cycle = bench.add_parser("cycle", help="picks per hour, cycle time, arm wait: concurrent vs sequential")
    _robot_configs(cycle)
    cycle.add_argument("--scenes", type=int, default=2)
    cycle.add_argument("--objects", type=int, default=4)
    cycle.add_argument("--seed", type=int, default=None)
    cycle.add_argument("--json", action="store_true", help="one JSON line")
    cycle.set_defaults(func=cmd_bench_cycle)

    mon = sub.add_parser("monitor", help="live view of every cell found over Zenoh")
    mon.add_argument("--connect", action="append", default=None, help="endpoint, e.g. tcp/127.0.0.1:7447")
    mon.add_argument("--cell", default=None, help="only this cell id")
    mon.add_argument("--json", action="store_true", help="one JSON line per message")
    mon.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    mon.add_argument("--zenoh-config", default=None, help="Zenoh JSON5 file: credentials, TLS")
    mon.set_defaults(func=cmd_monitor)

    cmd = sub.add_parser("cmd", help="send a command to a cell; exits non-zero when refused")
    cmd.add_argument("name", choices=["start", "pause", "resume", "stop", "estop"])
    cmd.add_argument("--cell", required=True)
    cmd.add_argument("--connect", action="append", default=None)
    cmd.add_argument("--timeout", type=float, default=5.0)
    cmd.add_argument("--zenoh-config", default=None, help="Zenoh JSON5 file: credentials, TLS")
    cmd.set_defaults(func=cmd_cmd)

    bench_bus = bench.add_parser("bus", help="state latency on loopback; cycle time with the bus on and off")
    bench_bus.add_argument("config", type=Path, nargs="?", default=Path("configs/ur5_sim.yaml"))
    bench_bus.add_argument("--samples", type=int, default=500)
    bench_bus.add_argument("--port", type=int, default=17900)
    bench_bus.add_argument("--scenes", type=int, default=1)
    bench_bus.add_argument("--objects", type=int, default=4)
    bench_bus.add_argument("--json", action="store_true")
    bench_bus.set_defaults(func=cmd_bench_bus)

    rep = sub.add_parser("report", help="recompute a session's metrics from its journal")
    rep.add_argument("session", type=Path)
    rep.add_argument("--json", action="store_true")
    rep.set_defaults(func=cmd_report)

    diagram = sub.add_parser("diagram", help="write the controller's state machine (Graphviz dot)")
    diagram.add_argument("--out", type=Path, default=Path("docs/state_machine.dot"))
    diagram.set_defaults(func=cmd_diagram)

    doctor = sub.add_parser("doctor", help="connect to every device of a config and report it; moves nothing")
    doctor.add_argument("config", type=Path)
    doctor.add_argument("--timeout", type=float, default=5.0, help="per device [s]")
    doctor.add_argument("--json", action="store_true")
    doctor.set_defaults(func=cmd_doctor)

    record = sub.add_parser("record", help="record camera frames for the replay driver")
    record.add_argument("config", type=Path)
    record.add_argument("--frames", type=int, default=5)
    record.add_argument("--out", type=Path, required=True)
    record.add_argument("--seed", type=int, default=0, help="sim: the scene to record")
    record.add_argument("--objects", type=int, default=None, help="sim: objects in the scene")
    record.add_argument("--empty", type=int, default=3, help="sim: empty-bin frames first (for calibration)")
    record.set_defaults(func=cmd_record)

    dataset = sub.add_parser("dataset", help="sim grasp trials labelled by outcome, for the CNN scorer")
    dataset.add_argument("config", type=Path, nargs="?", default=Path("configs/ur5_sim.yaml"))
    dataset.add_argument("--out", type=Path, default=Path("runs/dataset-l"))
    dataset.add_argument("--train", type=int, default=120, help="training scenes")
    dataset.add_argument("--val", type=int, default=25, help="validation scenes (unseen objects)")
    dataset.add_argument("--test", type=int, default=30, help="test scenes (unseen objects)")
    dataset.add_argument("--per-scene", type=int, default=20, help="candidates tried per scene")
    dataset.add_argument("--seed", type=int, default=0)
    dataset.set_defaults(func=cmd_dataset)

    train = sub.add_parser("train", help="train the CNN grasp scorer on a dataset (deterministic, CPU)")
    train.add_argument("--data", type=Path, default=Path("runs/dataset-l"))
    train.add_argument("--out", type=Path, default=Path("perception/data/grasp_cnn.pt"))
    train.add_argument("--epochs", type=int, default=25)
    train.add_argument("--seed", type=int, default=0)
    train.add_argument(
        "--extras",
        action="store_true",
        help="add class weights and symmetry augmentation to seed 000's recipe",
    )
    train.set_defaults(func=cmd_train)

    scenario = sub.add_parser(
        "scenario", help="run a scenario suite on sim robots, scored with ground truth after the fact"
    )
    scenario.add_argument("suite", type=Path, help="e.g. configs/scenarios/clutter8.yaml")
    scenario.add_argument(
        "--robot", action="append", default=None, help="ur5 | baxter | yumi | all (repeatable; default ur5)"
    )
    scenario.add_argument("--scenes", type=int, default=None, help="first N seeds of the suite (default all)")
    scenario.add_argument("--workers", type=int, default=None, help="scene processes (default: cores)")
    scenario.add_argument("--out", type=Path, default=Path("runs"), help="folder for the run")
    scenario.add_argument("--json", action="store_true", help="the report as one JSON line on stdout")
    scenario.add_argument(
        "--scorer",
        choices=["heuristic", "random", "cnn", "cnn+heuristic"],
        default=None,
        help="replace the configs' grasp scorer (for comparisons)",
    )
    scenario.set_defaults(func=cmd_scenario)

    detect = sub.add_parser("detect", help="perceive one seeded sim scene; write det.png and det.json")
    detect.add_argument("config", type=Path)
    detect.add_argument("--seed", type=int, default=0)
    detect.add_argument("--objects", type=int, default=None, help="objects in the pile (config default)")
    detect.add_argument("--out", type=Path, default=Path("det.png"))
    detect.add_argument("--gui", action="store_true", help="PyBullet window (needs a display)")
    detect.set_defaults(func=cmd_detect)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "connect", "unset") is None:
        args.connect = ["tcp/127.0.0.1:7447"]
    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)]
    logging.basicConfig(level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args))
    except CellError as exc:
        from cell.controller import CellFault

        print(f"error: {exc}", file=sys.stderr)
        return 1 if isinstance(exc, CellFault) else EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
