"""Recordings: `cell record` from a sim cell, replayed bit for bit, through perception unchanged."""

from __future__ import annotations

import asyncio
from pathlib import Path

import numpy as np
import pytest
import yaml

from cell.cli import main
from cell.config import load_config
from cell.hardware import build_drivers, connected
from core import RGBDFrame
from core.errors import ConfigError, DriverError
from drivers.real.replay import ReplayCamera, ReplayParams, read_frame
from perception.background import make_background
from perception.pipeline import GraspDetector, PerceptionParams
from perception.report import detection_json
from tests.conftest import UR5_SIM
from tests.perception.synthetic import HAND


def replay_config(tmp_path: Path, recording: Path, **extra: object) -> Path:
    """configs/ur5_sim.yaml with its camera swapped for the replay driver (and no world)."""
    data = yaml.safe_load(UR5_SIM.read_text())
    for kind in ("world", "arm", "gripper"):
        data.pop(kind)
    data["camera"] = {"driver": "replay", "path": str(recording), **extra}
    path = tmp_path / "replay.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_recorded_frames_replay_exactly_and_perceive_identically(tmp_path: Path) -> None:
    out = tmp_path / "rec"
    assert (
        main(["record", str(UR5_SIM), "--frames", "2", "--empty", "3", "--seed", "4", "--out", str(out)]) == 0
    )
    recorded = [read_frame(p) for p in sorted((out / "frames").glob("*.npz"))]
    assert len(recorded) == 5

    async def replayed() -> list[RGBDFrame]:
        drivers = build_drivers(load_config(replay_config(tmp_path, out)))
        async with connected(drivers):
            return [await drivers.camera.capture() for _ in range(5)]

    frames = asyncio.run(replayed())
    for a, b in zip(recorded, frames, strict=True):
        assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth, b.depth, equal_nan=True)
        assert a.intrinsics == b.intrinsics and np.array_equal(a.T_world_camera, b.T_world_camera)
        assert a.seq == b.seq

    params = PerceptionParams()

    def detections(source: list[RGBDFrame]) -> list[dict]:
        detector = GraspDetector(params, make_background(source[:3], params.background), HAND)
        out = []
        for frame in source[3:]:
            d = detection_json(detector.detect(frame))
            d.pop("timings_ms", None)
            out.append(d)
        return out

    live, again = detections(recorded), detections(frames)
    assert live == again and live[0]["grasps"], "the recorded scene has grasps, and replay finds the same"


def test_an_exhausted_recording_is_a_driver_error_unless_looping(tmp_path: Path) -> None:
    out = tmp_path / "rec"
    assert main(["record", str(UR5_SIM), "--frames", "1", "--empty", "0", "--out", str(out)]) == 0

    async def capture(n: int, loop: bool) -> None:
        camera = ReplayCamera("replay", ReplayParams(path=str(out), loop=loop), out)
        await camera.setup()
        try:
            for _ in range(n):
                await camera.capture()
        finally:
            await camera.shutdown()

    asyncio.run(capture(3, loop=True))
    with pytest.raises(DriverError, match="exhausted after 1 frames"):
        asyncio.run(capture(2, loop=False))


def test_a_missing_recording_or_a_bag_without_hand_eye_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no recording at"):
        build_drivers(load_config(replay_config(tmp_path, tmp_path / "nowhere")))
    bag = tmp_path / "x.bag"
    bag.write_bytes(b"")
    with pytest.raises(ConfigError, match="hand_eye"):
        load_config(replay_config(tmp_path, bag))
