"""Recorded frames played back as a camera: pickcell's own recordings and RealSense ``.bag`` files.

A pickcell recording is a folder (``cell record CONFIG --frames N --out DIR`` writes one from any
camera, sim or real)::

    recording.json          {"format": "pickcell-frames", "version": 1, "frames": N, "camera": ...}
    frames/000000.npz       rgb (H, W, 3) uint8; depth (H, W) float32 [m], NaN = no reading;
    frames/000001.npz       intrinsics [width, height, fx, fy, cx, cy]; distortion (5,);
    ...                     T_world_camera (4, 4); timestamp [s]; seq

Frames come back exactly as recorded (bit for bit), so perception sees what the device gave.
A ``.bag`` path is played through the RealSense driver (``pickcell[realsense]``) with the
hand-eye calibration from this section.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from pydantic import Field, model_validator

from core import CameraIntrinsics, RGBDFrame
from core.errors import ConfigError, DriverError
from core.params import StrictParams
from drivers.base import Camera
from drivers.real.clock import arrival_stamp
from drivers.real.hand_eye import PoseXyzRpy
from drivers.registry import DriverContext

FORMAT, VERSION = "pickcell-frames", 1
MANIFEST = "recording.json"


def frame_path(folder: Path, index: int) -> Path:
    return folder / "frames" / f"{index:06d}.npz"


def write_frame(folder: Path, index: int, frame: RGBDFrame) -> Path:
    """Store one frame of a recording (compressed NumPy arrays)."""
    path = frame_path(folder, index)
    path.parent.mkdir(parents=True, exist_ok=True)
    k = frame.intrinsics
    np.savez_compressed(
        path,
        rgb=frame.rgb,
        depth=frame.depth,
        intrinsics=np.array([k.width, k.height, k.fx, k.fy, k.cx, k.cy], dtype=np.float64),
        distortion=np.array(k.distortion, dtype=np.float64),
        T_world_camera=frame.T_world_camera,
        timestamp=np.float64(frame.timestamp),
        seq=np.int64(frame.seq),
    )
    return path


def write_manifest(folder: Path, frames: int, camera: str, source: str) -> None:
    manifest = {"format": FORMAT, "version": VERSION, "frames": frames, "camera": camera, "source": source}
    (folder / MANIFEST).write_text(json.dumps(manifest, indent=2), encoding="utf-8")


def read_frame(path: Path) -> RGBDFrame:
    """One recorded frame, exactly as it was captured."""
    with np.load(path) as data:
        w, h, fx, fy, cx, cy = (float(v) for v in data["intrinsics"])
        d = [float(v) for v in data["distortion"]]
        intrinsics = CameraIntrinsics(int(w), int(h), fx, fy, cx, cy, (d[0], d[1], d[2], d[3], d[4]))
        return RGBDFrame(
            data["rgb"],
            data["depth"],
            intrinsics,
            data["T_world_camera"],
            float(data["timestamp"]),
            int(data["seq"]),
        )


class ReplayParams(StrictParams):
    path: str = Field(description="a pickcell recording folder or a RealSense .bag file")
    loop: bool = Field(False, description="start again after the last frame")
    hand_eye: PoseXyzRpy | None = Field(None, description=".bag only: T_base_camera (see realsense)")
    robot_base: PoseXyzRpy = PoseXyzRpy()

    @model_validator(mode="after")
    def _bag_needs_hand_eye(self) -> ReplayParams:
        if self.path.endswith(".bag") and self.hand_eye is None:
            raise ValueError("a .bag recording carries no camera pose: give hand_eye (T_base_camera)")
        return self


class ReplayCamera(Camera):
    """Plays a recording back, one frame per capture."""

    Params: ClassVar[type[StrictParams]] = ReplayParams

    def __init__(self, name: str, params: ReplayParams, path: Path) -> None:
        super().__init__(name)
        self.params = params
        self.path = path
        self.frames: list[Path] = []
        self.index = 0
        self._bag: Camera | None = None

    @classmethod
    def from_params(cls, name: str, params: Any, context: DriverContext) -> ReplayCamera:
        base = context.config_file.parent if context.config_file is not None else Path.cwd()
        path = (base / params.path).resolve()
        if not path.exists():
            raise ConfigError(context.config_file, "camera.path", f"no recording at {path}")
        if path.suffix == ".bag":
            from drivers.real.realsense import PYREALSENSE2

            if not PYREALSENSE2.available():
                raise ConfigError(
                    context.config_file, "camera.path", f"a .bag needs pyrealsense2: {PYREALSENSE2.hint}"
                )
        return cls(name, params, path)

    async def _connect(self) -> None:
        if self.path.suffix == ".bag":
            from drivers.real.realsense import RealSenseCamera, RealSenseParams

            assert self.params.hand_eye is not None
            bag = RealSenseParams(
                bag=str(self.path), hand_eye=self.params.hand_eye, robot_base=self.params.robot_base
            )
            self._bag = RealSenseCamera(self.name, bag)
            await self._bag.setup()
            return
        manifest = self.path / MANIFEST
        if not manifest.is_file():
            raise DriverError(self.name, f"{self.path} is not a pickcell recording (no {MANIFEST})")
        info = json.loads(manifest.read_text(encoding="utf-8"))
        if info.get("format") != FORMAT or info.get("version") != VERSION:
            raise DriverError(
                self.name, f"{manifest}: format {info.get('format')} v{info.get('version')} not supported"
            )
        self.frames = sorted((self.path / "frames").glob("*.npz"))
        if not self.frames:
            raise DriverError(self.name, f"{self.path} holds no frames")
        self.index = 0

    async def _disconnect(self) -> None:
        if self._bag is not None:
            await self._bag.shutdown()
            self._bag = None

    async def describe(self) -> dict[str, str]:
        kind = "RealSense .bag" if self._bag is not None else f"pickcell recording, {len(self.frames)} frames"
        return {"source": str(self.path), "kind": kind, "loop": str(self.params.loop)}

    async def _capture(self) -> RGBDFrame:
        if self._bag is not None:
            return dataclasses.replace(await self._bag.capture(), timestamp=arrival_stamp())
        if self.index >= len(self.frames):
            if not self.params.loop:
                raise DriverError(self.name, f"recording exhausted after {len(self.frames)} frames")
            self.index = 0
        # Recorded times are history: a replayed frame is stamped when it is handed over.
        frame = dataclasses.replace(read_frame(self.frames[self.index]), timestamp=arrival_stamp())
        self.index += 1
        return frame
