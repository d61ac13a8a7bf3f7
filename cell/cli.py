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
import re
import sys
from collections.abc import Sequence
from pathlib import Path

import yaml

from cell.allocator import keep_freed_memory
from cell.bus import PEER_LISTEN, parse_endpoint
from cell.checks import check_reach
from cell.commands import (
    cmd_bench_bus,
    cmd_bench_cycle,
    cmd_bench_record,
    cmd_bench_sweep,
    cmd_cmd,
    cmd_diagram,
    cmd_monitor,
    cmd_replay,
    cmd_report,
    cmd_run,
    cmd_scenario,
)
from cell.config import CELL_ID, load_config
from cell.executive.commands import command_names
from cell.lab.detector_tools import cmd_evaluate
from cell.lab.sim_tools import (
    cmd_bench_motion,
    cmd_bench_perception,
    cmd_bench_world,
    cmd_coverage,
    cmd_dataset,
    cmd_detect,
    cmd_motion_demo,
    cmd_record,
    cmd_world_show,
)
from core.errors import CellError
from perception.pipeline import DETECTORS

EXIT_USER_ERROR = 2


def cmd_check(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    check_reach(config)
    print(yaml.safe_dump(config.resolved(), sort_keys=False), end="")
    for warning in config.warnings():
        print(f"warning: {warning}", file=sys.stderr)
    print(f"# {config.path}: valid", file=sys.stderr)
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


def cmd_train(args: argparse.Namespace) -> int:
    from rich.progress import Progress

    if args.model != "cnn":
        return _train_detector(args)
    from perception.model import DEFAULT_WEIGHTS
    from perception.train import EPOCHS, train

    epochs, out = args.epochs or EPOCHS, args.out or DEFAULT_WEIGHTS
    with Progress() as bar:
        task = bar.add_task("epochs", total=epochs)

        def on_epoch(epoch: int, row: dict[str, float]) -> None:
            bar.update(task, completed=epoch, description=f"epoch {epoch}: val {row['val_acc']:.3f}")

        card = train(Path(args.data), Path(out), args.seed, epochs, on_epoch, args.extras)
    args.out = out
    print(
        f"{args.out}: val accuracy {card['val_accuracy']:.3f}, test accuracy {card['test_accuracy']:.3f} "
        f"(unseen objects); top-ranked precision cnn {card['test_top_ranked_precision']['cnn']:.3f} vs "
        f"heuristic {card['test_top_ranked_precision']['heuristic']:.3f}; card and curves beside it"
    )
    return 0


def _train_detector(args: argparse.Namespace) -> int:
    from rich.progress import Progress

    from perception.detector_model import DEFAULT_DETECTOR_WEIGHTS
    from perception.detector_train import EPOCHS, train_detector

    if args.extras:
        raise CellError("--extras is for the cnn scorer only")
    for name in ("background.npz", "train_frames.npz", "val_frames.npz", "test_frames.npz"):
        if not (args.data / name).is_file():
            raise CellError(
                f"{args.data / name} not found: make the dataset with: cell dataset --out {args.data}"
            )
    params = load_config(args.config).perception
    epochs, out = args.epochs or EPOCHS[args.model], args.out or DEFAULT_DETECTOR_WEIGHTS[args.model]
    with Progress() as bar:
        task = bar.add_task("epochs", total=epochs)

        def on_epoch(epoch: int, row: dict[str, float]) -> None:
            text = (
                f"epoch {epoch}: loss {row['train_loss']:.3f}, val rectangle metric {row['val_metric']:.3f}"
            )
            bar.update(task, completed=epoch, description=text)

        card = train_detector(args.model, args.data, out, args.seed, epochs, on_epoch, params)
    print(
        f"{out}: rectangle metric (top-ranked per scene, unseen objects) val {card['val_scene_metric']:.3f}, "
        f"test {card['test_scene_hits']}/{card['test_scenes']}; card and curves beside it"
    )
    return 0


def cell_id_arg(value: str) -> str:
    if not re.fullmatch(CELL_ID, value):
        raise argparse.ArgumentTypeError(f"{value!r}: letters, digits, '_' and '-' only")
    return value


def positive_int(value: str) -> int:
    if not value.isdigit() or int(value) < 1:
        raise argparse.ArgumentTypeError(f"{value!r}: a whole number, 1 or more")
    return int(value)


def endpoint_arg(value: str) -> str:
    try:
        return parse_endpoint(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def cmd_router(args: argparse.Namespace) -> int:
    from cell.router import run_router

    return run_router(args.listen or list(PEER_LISTEN), args.zenoh_config, args.duration)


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
    bench_perc.add_argument(
        "--detector", choices=list(DETECTORS), default=None, help="candidates from (default: config)"
    )
    bench_perc.add_argument(
        "--default-allocator",
        action="store_true",
        help="leave glibc's malloc at its defaults (cell keeps freed memory: cell/allocator.py)",
    )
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
    run.add_argument(
        "--record", action="store_true", help="write runs/<session>/session.rrd for Rerun (pickcell[record])"
    )
    run.add_argument("--cell-id", type=cell_id_arg, default=None, help="run as this cell (config's cell_id)")
    run.add_argument(
        "--connect",
        type=endpoint_arg,
        action="append",
        default=None,
        help="join a fleet: a Zenoh client of this router, listening on nothing (docs/scale.md)",
    )
    run.set_defaults(func=cmd_run)

    router = sub.add_parser("router", help="a Zenoh router for a fleet of cells (loopback by default)")
    router.add_argument(
        "--listen", type=endpoint_arg, action="append", default=None, help="default tcp/127.0.0.1:7447"
    )
    router.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    router.add_argument("--zenoh-config", default=None, help="Zenoh JSON5 file: credentials, TLS")
    router.set_defaults(func=cmd_router)

    cycle = bench.add_parser("cycle", help="picks per hour, cycle time, arm wait: concurrent vs sequential")
    _robot_configs(cycle)
    cycle.add_argument("--scenes", type=int, default=2)
    cycle.add_argument("--objects", type=int, default=4)
    cycle.add_argument("--seed", type=int, default=None)
    cycle.add_argument("--json", action="store_true", help="one JSON line")
    cycle.set_defaults(func=cmd_bench_cycle)

    bench_rec = bench.add_parser(
        "record", help="--record's cost: scene wall time with and without, bytes per attempt"
    )
    bench_rec.add_argument("config", type=Path, nargs="?", default=Path("configs/ur5_sim.yaml"))
    bench_rec.add_argument("--scenes", type=int, default=3)
    bench_rec.add_argument("--objects", type=int, default=8)
    bench_rec.add_argument("--repeats", type=int, default=3, help="each repeat runs every scene both ways")
    bench_rec.add_argument("--seed", type=int, default=100)
    bench_rec.add_argument(
        "--baseline", action="store_true", help="also run each scene unrecorded twice: the machine's noise"
    )
    bench_rec.add_argument(
        "--fresh-recorder",
        action="store_true",
        help="a recorder process started for each recorded scene (as one cell run), not one kept across them",
    )
    bench_rec.add_argument("--json", action="store_true", help="one JSON line")
    bench_rec.set_defaults(func=cmd_bench_record)

    bench_sweep = bench.add_parser("sweep", help="scenes per hour: the local engine and Ray, 1 and 2 workers")
    bench_sweep.add_argument("suite", type=Path, nargs="?", default=Path("configs/scenarios/clutter8.yaml"))
    bench_sweep.add_argument("--robot", default="ur5")
    bench_sweep.add_argument("--scenes", type=int, default=8, help="the suite's first N seeds, every leg")
    bench_sweep.add_argument("--workers", type=positive_int, nargs="+", default=[1, 2])
    bench_sweep.add_argument(
        "--ray-address", default=None, help="a running cluster (default: a loopback-only one per leg)"
    )
    bench_sweep.add_argument("--json", action="store_true", help="one JSON line")
    bench_sweep.set_defaults(func=cmd_bench_sweep)

    mon = sub.add_parser("monitor", help="live view of every cell found over Zenoh")
    mon.add_argument("--connect", action="append", default=None, help="endpoint, e.g. tcp/127.0.0.1:7447")
    mon.add_argument("--cell", default=None, help="only this cell id")
    mon.add_argument("--json", action="store_true", help="one JSON line per message")
    mon.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    mon.add_argument("--zenoh-config", default=None, help="Zenoh JSON5 file: credentials, TLS")
    mon.set_defaults(func=cmd_monitor)

    cmd = sub.add_parser("cmd", help="send a command to a cell; exits non-zero when refused")
    cmd.add_argument("name", choices=command_names())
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

    rep = sub.add_parser(
        "report", help="recompute a session's metrics, or a scenario run's report, from the journals"
    )
    rep.add_argument("session", type=Path)
    rep.add_argument("--json", action="store_true")
    rep.add_argument(
        "--html",
        action="store_true",
        help="also write session.html (a scenario run: report.html and each scene's)",
    )
    rep.set_defaults(func=cmd_report)

    replay = sub.add_parser("replay", help="open a session's recording (session.rrd) in Rerun's viewer")
    replay.add_argument("session", type=Path, help="runs/<session> or its session.rrd")
    replay.add_argument("--web", action="store_true", help="serve the web viewer on 127.0.0.1 instead")
    replay.add_argument("--port", type=int, default=9090, help="--web: the web viewer's HTTP port")
    replay.add_argument("--grpc-port", type=int, default=9876, help="--web: the recording's gRPC port")
    replay.set_defaults(func=cmd_replay)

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

    train = sub.add_parser(
        "train", help="train the CNN grasp scorer or a rectangle detector on a dataset (deterministic, CPU)"
    )
    train.add_argument(
        "--model",
        choices=["cnn", "grpn", "regression"],
        default="cnn",
        help="cnn: seed 000's scorer; grpn: seed 003's detector; regression: seed 004's",
    )
    train.add_argument("--data", type=Path, default=Path("runs/dataset-l"))
    train.add_argument("--out", type=Path, default=None, help="weights file (default: the shipped one)")
    train.add_argument(
        "--epochs", type=int, default=None, help="default: 25 (cnn), 30 (grpn), 24 (regression)"
    )
    train.add_argument("--seed", type=int, default=0)
    train.add_argument(
        "--config",
        type=Path,
        default=Path("configs/ur5_sim.yaml"),
        help="grpn, regression: the cell config the dataset was made with (its perception settings)",
    )
    train.add_argument(
        "--extras",
        action="store_true",
        help="add class weights and symmetry augmentation to seed 000's recipe",
    )
    train.set_defaults(func=cmd_train)

    evaluate = sub.add_parser(
        "evaluate",
        help="each detector's top grasp on the dataset's test scenes: rectangle metric and a sim trial",
    )
    evaluate.add_argument("config", type=Path, nargs="?", default=Path("configs/ur5_sim.yaml"))
    evaluate.add_argument("--data", type=Path, default=Path("runs/dataset-l"))
    evaluate.add_argument(
        "--detector", action="append", choices=list(DETECTORS), help="repeatable; default all"
    )
    evaluate.add_argument("--json", action="store_true", help="one JSON line")
    evaluate.set_defaults(func=cmd_evaluate)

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
    scenario.add_argument(
        "--detector",
        choices=list(DETECTORS),
        default=None,
        help="replace the configs' candidate detector: analytic, grpn (seed 003), regression (seed 004)",
    )
    scenario.add_argument("--record", action="store_true", help="a session.rrd per scene (pickcell[record])")
    scenario.add_argument(
        "--engine",
        choices=["local", "ray"],
        default="local",
        help="where the scenes run (ray: pickcell[ray])",
    )
    scenario.add_argument(
        "--address",
        default=None,
        help="--engine ray: a running cluster's HOST:PORT (default: a loopback-only one for the run)",
    )
    scenario.add_argument(
        "--resume",
        type=Path,
        default=None,
        help="runs/<run>: run only its scenes not finished yet, then report",
    )
    scenario.set_defaults(func=cmd_scenario)

    detect = sub.add_parser("detect", help="perceive one seeded sim scene; write det.png and det.json")
    detect.add_argument("config", type=Path)
    detect.add_argument("--seed", type=int, default=0)
    detect.add_argument("--objects", type=int, default=None, help="objects in the pile (config default)")
    detect.add_argument("--out", type=Path, default=Path("det.png"))
    detect.add_argument(
        "--detector", choices=list(DETECTORS), default=None, help="candidates from (default: config)"
    )
    detect.add_argument("--compare", action="store_true", help="every detector side by side in one picture")
    detect.add_argument("--gui", action="store_true", help="PyBullet window (needs a display)")
    detect.set_defaults(func=cmd_detect)
    coverage = sub.add_parser(
        "coverage", help="share of visible objects of seeded sim piles that get a validated grasp"
    )
    coverage.add_argument("config", type=Path, nargs="?", default=Path("configs/ur5_sim.yaml"))
    coverage.add_argument("--seeds", default="12", help="N (seeds 0..N-1) or FIRST:END")
    coverage.add_argument("--objects", type=int, default=8, help="objects per pile")
    coverage.add_argument("--json", action="store_true", help="one JSON line")
    coverage.set_defaults(func=cmd_coverage)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # to run itself again (a Ray namespace)
    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)]
    logging.basicConfig(level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if not getattr(args, "default_allocator", False):
        keep_freed_memory()  # perception's per-frame buffers reuse pages instead of faulting them in
    try:
        return int(args.func(args))
    except CellError as exc:
        from cell.executive.controller import CellFault

        print(f"error: {exc}", file=sys.stderr)
        return 1 if isinstance(exc, CellFault) else EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
