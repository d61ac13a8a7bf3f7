"""Frames and their tried rectangles, the data the rectangle detectors (seeds 003 and 004) learn from.

``cell dataset`` tries up to ``per_scene`` validated grasps of each scene with the free-floating
hand; every tried rectangle is kept here with its outcome (held or not) beside the scene's whole
frame, so a detector sees exactly what the cell's camera saw and a held rectangle is a labelled
positive, as Cornell's hand-drawn rectangles are for the seeds. A split's file holds:

- ``rgb`` (S, H, W, 3) uint8 and ``depth`` (S, H, W) float32 [m] (NaN invalid), one per scene;
- ``seed`` (S,) the scene's seed, ``T_world_camera`` (S, 4, 4), ``intrinsics`` (7,) and
  ``distortion`` (5,), ``bin_box`` (4,) the pick bin's image box ``(u0, v0, u1, v1)`` [px];
- ``rects`` (N, 5) float32 ``(u, v, opening, finger_width, angle)`` [px, px, px, px, rad] in the
  frame, ``rect_scene`` (N,) the scene's index, ``rect_held`` (N,) uint8 the outcome.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from core import CameraIntrinsics, RGBDFrame
from perception.types import GraspRect

FloatArray = npt.NDArray[np.float64]


def rect_row(rect: GraspRect) -> tuple[float, float, float, float, float]:
    """``rect`` as ``(u, v, opening, finger_width, angle)``, the rotated-box row of
    :mod:`perception.rotated`."""
    return (rect.center[0], rect.center[1], rect.opening, rect.finger_width, rect.angle)


def _intrinsics_row(k: CameraIntrinsics) -> npt.NDArray[np.float64]:
    return np.array([k.width, k.height, k.fx, k.fy, k.cx, k.cy, 0.0])


def _intrinsics(row: npt.NDArray[np.float64], distortion: npt.NDArray[np.float64]) -> CameraIntrinsics:
    w, h, fx, fy, cx, cy, _ = row.tolist()
    d = tuple(float(x) for x in distortion)
    return CameraIntrinsics(int(w), int(h), fx, fy, cx, cy, (d[0], d[1], d[2], d[3], d[4]))


@dataclass
class FrameRecorder:
    """Collects a split's frames and tried rectangles while ``cell dataset`` runs; ``bin_box`` is
    the pick bin's image box ``(u0, v0, u1, v1)`` [px] (:func:`perception.rgd.bin_box`)."""

    bin_box: tuple[int, int, int, int]
    rgb: list[npt.NDArray[np.uint8]] = field(default_factory=list)
    depth: list[npt.NDArray[np.float32]] = field(default_factory=list)
    poses: list[FloatArray] = field(default_factory=list)
    seeds: list[int] = field(default_factory=list)
    rects: list[tuple[float, float, float, float, float]] = field(default_factory=list)
    rect_scene: list[int] = field(default_factory=list)
    held: list[int] = field(default_factory=list)
    intrinsics: CameraIntrinsics | None = None

    def add(self, seed: int, frame: RGBDFrame, rects: Sequence[GraspRect], held: Sequence[int]) -> None:
        """One scene: its frame and the rectangles tried on it, ``held`` 1 where the hand held."""
        if len(rects) != len(held):
            raise ValueError(f"{len(rects)} rectangles but {len(held)} outcomes")
        index = len(self.seeds)
        self.rgb.append(frame.rgb)
        self.depth.append(frame.depth)
        self.poses.append(frame.T_world_camera)
        self.seeds.append(seed)
        self.intrinsics = frame.intrinsics
        self.rects += [rect_row(r) for r in rects]
        self.rect_scene += [index] * len(rects)
        self.held += list(held)

    def save(self, path: Path) -> None:
        if self.intrinsics is None:
            raise ValueError("no scene recorded")
        np.savez_compressed(
            path,
            rgb=np.stack(self.rgb),
            depth=np.stack(self.depth),
            T_world_camera=np.stack(self.poses),
            seed=np.array(self.seeds, np.int64),
            intrinsics=_intrinsics_row(self.intrinsics),
            distortion=np.array(self.intrinsics.distortion),
            rects=np.array(self.rects, np.float32).reshape(-1, 5),
            rect_scene=np.array(self.rect_scene, np.int32),
            rect_held=np.array(self.held, np.uint8),
            bin_box=np.array(self.bin_box, np.int32),
        )


@dataclass(frozen=True)
class SceneSet:
    """A split's scenes: frames, and the rectangles tried on them.

    Attributes:
        frames: One frame per scene.
        seeds: (S,) the scenes' seeds.
        rects: (N, 5) ``(u, v, opening, finger_width, angle)`` [px, rad].
        rect_scene: (N,) index into ``frames``.
        held: (N,) bool, the hand held an object.
        bin_box: The pick bin's image box ``(u0, v0, u1, v1)`` [px].
    """

    frames: list[RGBDFrame]
    seeds: npt.NDArray[np.int64]
    rects: npt.NDArray[np.float32]
    rect_scene: npt.NDArray[np.int32]
    held: npt.NDArray[np.bool_]
    bin_box: tuple[int, int, int, int]

    def positives(self, scene: int) -> npt.NDArray[np.float32]:
        """(M, 5) the held rectangles of scene ``scene``: its ground truth for the rectangle metric."""
        return self.rects[(self.rect_scene == scene) & self.held]


def load_scenes(path: Path) -> SceneSet:
    """Read a split's ``<split>_frames.npz``.

    Raises:
        FileNotFoundError: No such file (the dataset predates format 2: rerun ``cell dataset``).
    """
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found (make it with: cell dataset)")
    with np.load(path) as d:
        k = _intrinsics(d["intrinsics"], d["distortion"])
        frames = [
            RGBDFrame(rgb, depth, k, pose, 0.0, i)
            for i, (rgb, depth, pose) in enumerate(
                zip(d["rgb"], d["depth"], d["T_world_camera"], strict=True)
            )
        ]
        u0, v0, u1, v1 = (int(x) for x in d["bin_box"])
        return SceneSet(
            frames, d["seed"], d["rects"], d["rect_scene"], d["rect_held"].astype(bool), (u0, v0, u1, v1)
        )


def save_background(path: Path, frames: Sequence[RGBDFrame]) -> None:
    """The empty-bin frames a dataset's background model is built from."""
    np.savez_compressed(
        path,
        rgb=np.stack([f.rgb for f in frames]),
        depth=np.stack([f.depth for f in frames]),
        T_world_camera=frames[0].T_world_camera,
        intrinsics=_intrinsics_row(frames[0].intrinsics),
        distortion=np.array(frames[0].intrinsics.distortion),
    )


def load_background(path: Path) -> list[RGBDFrame]:
    """The empty-bin frames :func:`save_background` wrote."""
    with np.load(path) as d:
        k = _intrinsics(d["intrinsics"], d["distortion"])
        return [
            RGBDFrame(rgb, depth, k, d["T_world_camera"], 0.0, i)
            for i, (rgb, depth) in enumerate(zip(d["rgb"], d["depth"], strict=True))
        ]
