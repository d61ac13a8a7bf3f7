"""The controller's commands: run, report, diagram, monitor, cmd, and the cycle and bus benchmarks.

Split from :mod:`cell.cli`, which keeps the parser and the sim-only tools.
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from cell.bus import PEER_LISTEN
from cell.config import CellConfig, load_config
from cell.events import Ending


def _with_overrides(config: CellConfig, args: argparse.Namespace) -> CellConfig:
    """Apply ``--gui``, ``--realtime`` and ``--objects`` to the world section of a sim config."""
    update = {k: True for k in ("gui", "realtime") if getattr(args, k, False)}
    return config.with_world(objects=getattr(args, "objects", None), **update)


def cmd_run(args: argparse.Namespace) -> int:
    from cell.checks import check_reach
    from cell.lab.scenario import sim_stage  # fills the bin of a sim cell; None on hardware
    from cell.progress import RunView
    from cell.run import run_session

    config = _with_overrides(load_config(args.config), args).as_fleet_member(
        args.cell_id, tuple(args.connect) if args.connect else None
    )
    check_reach(config)
    for warning in config.warnings():
        print(f"warning: {warning}", file=sys.stderr)
    seed = config.seed if args.seed is None else args.seed
    result = run_session(
        config,
        args.scenes,
        seed,
        RunView,
        wait_for_start=args.wait_start,
        stage=sim_stage,
        record=args.record,
    )
    if result.how is not Ending.CLEARED and result.how is not Ending.GAVE_UP:
        print(f"{result.folder}: session ended {result.how.value}", file=sys.stderr)
    return result.exit_code


def cmd_bench_cycle(args: argparse.Namespace) -> int:
    import tempfile

    from cell.lab.scenario import sim_stage
    from cell.run import run_session

    rows: dict[str, Any] = {}
    for path in args.configs:
        base = load_config(path)
        rows[base.cell_id] = {}
        for concurrency in (True, False):
            config = dataclasses.replace(
                base, controller=base.controller.model_copy(update={"concurrency": concurrency})
            )
            with tempfile.TemporaryDirectory() as root:
                m = run_session(
                    config,
                    args.scenes,
                    base.seed if args.seed is None else args.seed,
                    None,
                    Path(root),
                    objects=args.objects,
                    stage=sim_stage,
                ).metrics
            rows[base.cell_id]["concurrent" if concurrency else "sequential"] = {
                "attempts": m.attempts,
                "success_rate": m.success_rate,
                "picks_per_hour_clock": m.picks_per_hour_clock,
                "cycle_s_mean": m.cycle_s_mean,
                "arm_wait_s_mean": m.arm_wait_s_mean,
                "arm_wait_s_total": m.arm_wait_s_total,
                "perception_ms_mean": m.perception_ms_mean,
            }
    result = {"benchmark": "cycle", "scenes": args.scenes, "objects": args.objects, "cells": rows}
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0


def cmd_bench_record(args: argparse.Namespace) -> int:
    from cell.bench_record import bench_record

    def on_pair(done: int, total: int, ratio: float) -> None:
        print(f"pair {done}/{total}: recorded / unrecorded {ratio:.3f}", file=sys.stderr)

    result = bench_record(
        args.config,
        args.scenes,
        args.objects,
        args.repeats,
        args.seed,
        args.baseline,
        args.fresh_recorder,
        on_pair,
    )
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0


def cmd_bench_sweep(args: argparse.Namespace) -> int:
    from cell.lab.bench_sweep import sweep

    def on_leg(leg: dict[str, Any]) -> None:
        rate = f"{leg['wall_s']:.1f} s, {leg['scenes_per_hour']:.0f} scenes/h"
        print(f"{leg['engine']:<5} x{leg['workers']}: {rate}", file=sys.stderr)

    result = sweep(args.suite, args.robot, args.scenes, args.workers, args.ray_address, on_leg)
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from cell.progress import print_metrics
    from cell.session import report

    if (Path(args.session) / "report.json").is_file():  # a scenario run: rescore all its scenes
        return _report_scenario_run(Path(args.session), args.json, args.html)

    session = report(Path(args.session))
    if args.html:
        from cell.session_page import write_session_page

        print(f"page: {write_session_page(Path(args.session))}", file=sys.stderr)
    if args.json:
        print(json.dumps(session.as_json()))
    else:
        print_metrics(Path(args.session).name, session.metrics)
        print(f"ended: {session.ended}")
        for line in session.damaged:
            print(f"journal line {line.number}: {line.reason}")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from cell.replay import replay

    return replay(Path(args.session), args.web, args.port, args.grpc_port)


def cmd_diagram(args: argparse.Namespace) -> int:
    from cell.executive.machine import export_diagram

    export_diagram(str(args.out))
    print(f"{args.out}: state machine as Graphviz dot (render: dot -Tpng {args.out} -o cell.png)")
    return 0


def cmd_monitor(args: argparse.Namespace) -> int:
    from cell.monitor import monitor

    return monitor(args.connect or list(PEER_LISTEN), args.cell, args.json, args.duration, args.zenoh_config)


def cmd_cmd(args: argparse.Namespace) -> int:
    from cell.monitor import print_command_reply, send_command

    connect = args.connect or list(PEER_LISTEN)
    reply = send_command(connect, args.cell, args.name, args.timeout, args.zenoh_config)
    return print_command_reply(reply, args.cell, args.name)


def cmd_bench_bus(args: argparse.Namespace) -> int:
    from cell.bench_bus import cycle_with_and_without_bus, state_latency

    result = {
        "benchmark": "bus",
        "state_latency": asyncio.run(state_latency(args.samples, args.port)),
        "cycle": cycle_with_and_without_bus(args.config, args.scenes, args.objects),
    }
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0


def cmd_scenario(args: argparse.Namespace) -> int:
    import os

    from rich.console import Console

    from cell.lab.scenario_page import write_scenario_page
    from cell.lab.scenario_report import plot_faults, plot_report, print_report
    from cell.lab.scenario_runner import run_suite
    from cell.lab.scenario_suite import GraspMethod, load_suite
    from cell.lab.scene_engines import LocalEngine, RayEngine, SceneEngine, require_ray

    suite = load_suite(args.suite)
    robots = list(suite.robots) if "all" in (args.robot or []) else (args.robot or ["ur5"])
    # Progress goes to stderr, so --json leaves stdout to the JSON alone.
    console = Console(stderr=True, highlight=False)

    def on_scene(result: dict[str, Any], done: int, total: int) -> None:
        attempts = result["attempts"]
        ok = sum(a["success"] for a in attempts if a.get("action", "grasp") != "push")
        pushes = sum(1 for a in attempts if a.get("action") == "push")
        state = "cleared" if result["cleared"] else f"{result['left']} left"
        injected = (
            f"{result['injected']['name']}: ends {result['injected']['state']}, "
            if "injected" in result
            else ""
        )
        console.print(
            f"[{done:>3}/{total}] {result['robot']:<6} seed {result['seed']:>5}: {injected}"
            f"{ok}/{len(attempts) - pushes} grasps ok, {pushes} pushes, "
            f"{result['placed']}/{result['objects']} placed, {state}"
            + (f", fault: {result['fault']}" if result["fault"] else "")
        )

    workers = args.workers or os.cpu_count() or 1
    if args.record:
        from cell.recording import require_rerun

        require_rerun()  # before any scene starts
    engine: SceneEngine = LocalEngine(workers)
    if args.engine == "ray":
        require_ray()  # before any scene starts
        if args.address is None:
            return _in_a_loopback_ray_cluster(args, workers)
        engine = RayEngine(args.address, args.workers)
    method = GraspMethod(args.scorer, args.detector)
    report = run_suite(
        suite, robots, args.scenes, workers, args.out, on_scene, method, args.record, engine, args.resume
    )
    plot_report(report, Path(report["folder"]) / "report.png")
    write_scenario_page(report, Path(report["folder"]))  # each scene's page was written beside its journal
    if report.get("faults"):
        plot_faults(report["faults"], Path(report["folder"]) / "report_faults.png")
    if args.json:
        brief = {
            **{k: v for k, v in report.items() if k != "robots"},
            "robots": {
                robot: {k: v for k, v in row.items() if k != "scenes_detail"}
                for robot, row in report["robots"].items()
            },
        }
        print(json.dumps(brief))
    else:
        width = None if sys.stdout.isatty() else 170  # a file or pipe: room for every column
        print_report(report, Console(file=sys.stdout, highlight=False, width=width))
    return 0


def _in_a_loopback_ray_cluster(args: argparse.Namespace, workers: int) -> int:
    """This ``cell scenario`` again, joined to a Ray head of ``workers`` CPUs that network and
    process namespaces with only loopback hold (Ray itself binds every interface): nothing of the
    cluster is reachable from outside this machine, and it is gone when the run ends.

    Raises:
        CellError: No such namespace can be made here (the message says what to do instead).
    """
    import shlex

    from cell.lab.ray_loopback import RAY_PORT, check_namespace, run_in_loopback_namespace

    check_namespace()
    again = [sys.executable, "-m", "cell.cli", *args.argv, "--address", f"127.0.0.1:{RAY_PORT}"]
    return run_in_loopback_namespace(shlex.join(again), workers)


def _report_scenario_run(folder: Path, as_json: bool, html: bool) -> int:
    from rich.console import Console

    from cell.lab.scenario_report import plot_report, print_report
    from cell.lab.scenario_runner import rescore

    report = rescore(folder)
    plot_report(report, folder / "report.png")
    if html:
        from cell.lab.scenario_page import write_scenario_page, write_scene_pages

        write_scene_pages(report)
        print(f"page: {write_scenario_page(report, folder)}", file=sys.stderr)
    if as_json:
        print(json.dumps(report))
    else:
        print_report(
            report, Console(file=sys.stdout, highlight=False, width=None if sys.stdout.isatty() else 170)
        )
    return 0
