"""`--record`: a sim session's recording, read back through Rerun's own API, agrees with the journal;
recording does not change what the cell does; `cell replay --web` serves it on loopback."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import urllib.request
from collections import defaultdict
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pytest
import rerun
import rerun.chunk

from cell import recording
from cell.cli import main
from cell.config import load_config
from cell.events import AttemptStarted, CellEvent, Detected, StateChanged
from cell.hand import hand_model
from cell.journal import read_journal
from cell.lab.scenario import sim_stage
from cell.metrics import SessionMetrics
from cell.recording import RECORDING, RecordingSpec, SessionRecorder
from cell.recording_log import ENTITY, SIM_TIMELINE
from cell.run import SessionResult, run_session
from motion.robots import robot_spec
from perception.types import Reject
from tests.conftest import REPO, free_port

REASONS = {reason.value for reason in Reject}  # a rejected candidate's label starts with its reason
SEED, OBJECTS = 3, 3  # a scene the UR5 clears in a few attempts (tests/cell/test_sim_session.py)


@dataclass
class Seen:
    """A view beside the recorder: what the event stream carried, to compare with the file."""

    frames: list[int] = field(default_factory=list)
    grasps_per_attempt: list[int] = field(default_factory=list)

    def on_event(self, event: CellEvent) -> None:
        if isinstance(event, Detected):
            self.frames.append(event.frame.seq)
        elif isinstance(event, AttemptStarted):
            self.grasps_per_attempt.append(len(event.detection.grasps))

    def final(self, metrics: SessionMetrics) -> None:
        pass


@dataclass(frozen=True)
class Recorded:
    result: SessionResult
    seen: Seen
    journal: list[dict[str, Any]]


def _session(root: Path, record: bool) -> Recorded:
    seen = Seen()
    config = load_config(REPO / "configs" / "ur5_sim.yaml")
    result = run_session(
        config, 1, SEED, lambda _id, _folder: seen, root, OBJECTS, stage=sim_stage, record=record
    )
    return Recorded(result, seen, read_journal(result.folder / "journal.jsonl"))


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Recorded]:
    # A misused Rerun call raises (and fails the recording) instead of warning: the recorder's
    # process reads this from its environment.
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("RERUN_STRICT", "1")
        yield _session(tmp_path_factory.mktemp("recorded"), record=True)


def read_rows(path: Path) -> dict[str, list[dict[str, Any]]]:
    """Every non-static row of the recording, by entity path, ordered by sim time."""
    rows: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for chunk in rerun.chunk.RrdReader(path).stream():
        if chunk.is_static:
            rows[chunk.entity_path + ":static"].append({})
            continue
        batch = chunk.to_record_batch()
        columns = {}
        for name, column in zip(batch.schema.names, batch.columns, strict=True):
            if pa.types.is_timestamp(column.type) or pa.types.is_duration(column.type):
                column = column.cast(pa.int64())  # time columns as integer nanoseconds
            columns[name] = column.to_pylist()
        rows[chunk.entity_path] += [
            dict(zip(columns, values, strict=True)) for values in zip(*columns.values(), strict=True)
        ]
    for entity in rows:
        rows[entity].sort(key=lambda r: (r.get(SIM_TIMELINE) is None, r.get(SIM_TIMELINE) or 0))
    return rows


def _ns(t: float) -> int:
    return round(t * 1e9)


def test_the_recording_reads_back_as_the_journal_tells_the_session(recorded: Recorded) -> None:
    journal, seen = recorded.journal, recorded.seen
    rows = read_rows(recorded.result.folder / RECORDING)
    attempts = [r for r in journal if r["kind"] == "attempt"]
    assert attempts and recorded.result.how.value == "cleared"

    recorded_paths = {"rgb", "depth", "grasps", "rejected", "regions", "candidates", "grasp", "pick_bin"}
    recorded_paths |= {"joints", "tcp_path", "state", "events", "attempts"}
    for name in recorded_paths:
        assert "/" + ENTITY[name] in rows, name
    assert "/world/camera:static" in rows  # the pinhole: depth shows in 3-D
    assert any(path.startswith("/world/cell/pick_bin") for path in rows)  # the layout, static

    def entity(name: str) -> list[dict[str, Any]]:
        return rows["/" + ENTITY[name]]

    # Every perceived frame, once, in order; the attempts' frames among them; depth in millimetres
    # under a pinhole of its own resolution.
    frames = entity("rgb")
    assert len(frames) == len(seen.frames) == len(entity("depth"))
    assert {r["DepthImage:meter"][0] for r in entity("depth")} == {1000.0}
    labels = [label for r in rows["/" + ENTITY["rejected"]] for label in r["LineStrips2D:labels"] or []]
    assert labels and {label.split(":")[0] for label in labels} <= REASONS
    assert {a["frame_seq"] for a in attempts} <= set(seen.frames)

    # Per attempt: its validated grasps in 3-D, and the chosen grasp where the journal has it.
    candidates = entity("candidates")
    assert [len(r["Points3D:positions"]) for r in candidates] == seen.grasps_per_attempt
    assert [r["attempt"] for r in candidates] == list(range(1, len(attempts) + 1))
    chosen = [r for r in entity("grasp") if r.get("Transform3D:translation")]  # not the clears
    assert len(entity("grasp")) - len(chosen) == len(attempts)  # cleared as each attempt starts
    journaled = [a for a in attempts if a["grasp"] is not None]
    assert len(chosen) == len(journaled)
    for row, a in zip(chosen, journaled, strict=True):
        np.testing.assert_allclose(row["Transform3D:translation"][0], a["grasp"]["position_m"], atol=1e-6)
    assert [r["Scalars:scalars"][0] for r in rows["/" + ENTITY["attempt"] + "/success"]] == [
        float(a["success"]) for a in attempts
    ]

    # The state machine's timeline: every journaled transition, in order, at its time.
    states = [r for r in journal if r["kind"] == "state"]
    logged = entity("state")
    assert [r["TextLog:text"][0] for r in logged] == [
        f"{s['source']} -> {s['state']} ({s['event']})" for s in states
    ]
    assert [r[SIM_TIMELINE] for r in logged] == [_ns(s["t"]) for s in states]

    # The commanded joint paths cover the arm's motion time (thinned, never past the session).
    joint_times = np.array([r[SIM_TIMELINE] for r in entity("joints")]) / 1e9
    assert len(joint_times) > 10 and joint_times.max() <= journal[-1]["t"] + 1e-6


def test_recording_does_not_change_what_the_cell_does(recorded: Recorded, tmp_path: Path) -> None:
    plain = _session(tmp_path, record=False)
    assert not (plain.result.folder / RECORDING).exists()

    def decisions(journal: list[dict[str, Any]]) -> list[tuple[Any, ...]]:
        return [
            (a["index"], a["action"], a["success"], a["failure"], a["grasp"] and a["grasp"]["position_m"])
            for a in journal
            if a["kind"] == "attempt"
        ]

    assert decisions(plain.journal) == decisions(recorded.journal)
    assert [r["state"] for r in plain.journal if r["kind"] == "state"] == [
        r["state"] for r in recorded.journal if r["kind"] == "state"
    ]


def test_record_without_rerun_says_how_to_install_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    real = recording.importlib.util.find_spec
    monkeypatch.setattr(
        recording.importlib.util, "find_spec", lambda name, *a: None if name == "rerun" else real(name, *a)
    )
    monkeypatch.chdir(tmp_path)
    code = main(["run", str(REPO / "configs" / "ur5_sim.yaml"), "--record"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err == ["error: recording needs Rerun, an optional extra: pip install 'pickcell[record]'"]
    assert not (tmp_path / "runs").exists()  # nothing started


def test_replay_web_serves_the_viewer_on_loopback(recorded: Recorded) -> None:
    port, grpc_port = free_port(), free_port()
    cell = Path(sys.executable).parent / "cell"
    # CI set: Rerun's viewer keeps its usage analytics off (it sends nothing beyond loopback).
    env = {**os.environ, "CI": "1"}
    proc = subprocess.Popen(
        [
            str(cell),
            "replay",
            str(recorded.result.folder),
            "--web",
            "--port",
            str(port),
            "--grpc-port",
            str(grpc_port),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    try:
        deadline, status = time.monotonic() + 60.0, None
        while time.monotonic() < deadline and status is None:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2.0) as reply:
                    status = reply.status
            except OSError:
                time.sleep(0.5)
        assert status == 200
        with socket.create_connection(("127.0.0.1", grpc_port), timeout=5.0):
            pass  # the recording's gRPC server answers on loopback too
    finally:
        proc.terminate()
        out, _ = proc.communicate(timeout=30)
    assert (
        f"web viewer: http://127.0.0.1:{port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc_port}%2Fproxy"
        in out
    )
    assert f"127.0.0.1:{grpc_port}" in out and "0.0.0.0" not in out  # bound to loopback only


def test_replay_of_a_session_without_a_recording_names_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["replay", str(tmp_path)]) == 2
    assert "no session.rrd here" in capsys.readouterr().err


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid``, from /proc."""
    children = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            children.append(int(stat.parent.name))
    return children


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_a_recording_keeps_what_came_when_the_cell_is_killed(tmp_path: Path) -> None:
    cell = Path(sys.executable).parent / "cell"
    config = REPO / "configs" / "ur5_sim.yaml"
    proc = subprocess.Popen(
        [str(cell), "run", str(config), "--record", "--objects", str(OBJECTS), "--seed", str(SEED)],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline, journal = time.monotonic() + 120.0, None
        while time.monotonic() < deadline and proc.poll() is None:
            journals = list(tmp_path.glob("runs/*/journal.jsonl"))
            # Killed after its second attempt: the first's events are surely in the recorder's
            # process by then (not in the cell's queue, which the kill discards).
            if journals and sum(r["kind"] == "attempt" for r in read_journal(journals[0])) >= 2:
                journal = journals[0]
                break
            time.sleep(0.1)
        assert journal is not None and proc.poll() is None, "the session ended before its second attempt"
        recorders = _children(proc.pid)
        assert len(recorders) == 1
    finally:
        proc.kill()  # no session end, no close: the recorder sees its pipe end
        proc.wait()
    deadline = time.monotonic() + 60.0
    while _running(recorders[0]) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _running(recorders[0])  # it ended with the cell, not orphaned

    records = read_journal(journal)
    rows = read_rows(journal.parent / RECORDING)
    assert rows["/" + ENTITY["rgb"]] and rows["/" + ENTITY["attempts"]]
    # The states it got are the journal's, in order, up to the kill; at least up to the first
    # attempt's end, which came well before the kill.
    states = [f"{r['source']} -> {r['state']} ({r['event']})" for r in records if r["kind"] == "state"]
    first_attempt = next(i for i, r in enumerate(records) if r["kind"] == "attempt")
    before = sum(1 for r in records[:first_attempt] if r["kind"] == "state")
    logged = [r["TextLog:text"][0] for r in rows["/" + ENTITY["state"]]]
    assert before <= len(logged) and logged == states[: len(logged)]


@pytest.mark.parametrize("noticed", ["at_close", "while_sending"])
def test_a_recording_that_fails_is_logged_once_and_the_session_goes_on(
    tmp_path: Path, caplog: pytest.LogCaptureFixture, noticed: str
) -> None:
    config = load_config(REPO / "configs" / "ur5_sim.yaml")
    hand = hand_model(robot_spec("ur5").gripper, config.perception, config.motion)
    spec = RecordingSpec(tmp_path / RECORDING, "failing", config.layout, "ur5", np.eye(4), hand, True)
    recorder = SessionRecorder(spec)
    recorder.on_event(StateChanged("start", "idle", "calibrating", 0.0))
    recorder.on_event(Detected(None, None, 0.0))  # type: ignore[arg-type]  # a frame it cannot write
    if noticed == "while_sending":  # the process has ended before the next events: a broken pipe
        deadline = time.monotonic() + 60.0
        while recorder._process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
    for i in range(50):  # the session goes on, whether the recorder has failed yet or not
        recorder.on_event(StateChanged("tick", "calibrating", "calibrating", 0.1 * i))
        time.sleep(0.01)
    cost = recorder.close()
    failures = [r for r in caplog.records if r.levelname == "ERROR" and "recording to" in r.getMessage()]
    assert len(failures) == 1 and "AttributeError" in failures[0].getMessage()
    assert cost.process_cpu_s > 0.0
