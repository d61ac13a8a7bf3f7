"""``cell report`` says how a session ended and names every damaged journal line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cell.cli import main

ATTEMPT = {
    "kind": "attempt",
    "scene": 0,
    "index": 1,
    "success": True,
    "failure": None,
    "cycle_s": 8.0,
    "perception_ms": 5.0,
    "wait_s": 0.005,
}


def session(tmp_path: Path, lines: list[bytes]) -> Path:
    folder = tmp_path / "ur5-sim-20261215T000000Z"
    folder.mkdir()
    (folder / "journal.jsonl").write_bytes(b"".join(lines))
    return folder


def line(record: dict) -> bytes:
    return (json.dumps({"schema": 1, **record}) + "\n").encode()


def report(folder: Path, capsys: pytest.CaptureFixture[str]) -> dict:
    assert main(["report", str(folder), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("how", ["cleared", "gave_up", "stopped", "estopped", "fault", "interrupted"])
def test_the_report_says_how_the_session_ended(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], how: str
) -> None:
    folder = session(
        tmp_path, [line(ATTEMPT), line({"kind": "session_end", "how": how, "scenes": 1, "t": 9.0})]
    )
    assert report(folder, capsys)["ended"] == how
    assert json.loads((folder / "summary.json").read_text())["ended"] == how


def test_a_session_without_an_end_record_was_killed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = session(tmp_path, [line(ATTEMPT), line(ATTEMPT)[:-9]])  # the second line cut by SIGKILL
    result = report(folder, capsys)
    assert result["ended"] == "killed" and result["attempts"] == 1
    assert result["damaged_lines"] == [
        {"line": 2, "reason": "cut short (the session was killed while writing it)"}
    ]


def test_damaged_lines_are_named_by_number_and_the_rest_still_counts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lines = [line(ATTEMPT), b'{"kind": "attempt", "sc\n', b"\xff\xfe not utf-8\n", b"[1, 2]\n", line(ATTEMPT)]
    folder = session(
        tmp_path, [*lines, line({"kind": "session_end", "how": "gave_up", "scenes": 1, "t": 9.0})]
    )
    result = report(folder, capsys)
    assert result["attempts"] == 2 and result["ended"] == "gave_up"
    assert [(d["line"], d["reason"].split(" (")[0]) for d in result["damaged_lines"]] == [
        (2, "not JSON"),
        (3, "invalid UTF-8"),
        (4, "not a JSON object"),
    ]
    assert main(["report", str(folder)]) == 0  # the table too, naming them, without a traceback
    out = capsys.readouterr().out
    assert "journal line 3: invalid UTF-8" in out and "ended: gave_up" in out
