"""The rectangle detectors' input: RGD images of the pick bin (seed 004's red, green and depth).

Seed 004 replaces the blue channel with depth after subtracting the background; here the third
channel is the height above the empty bin (the cell's background model), scaled so 0 is the
floor and 1 is ``HEIGHT_RANGE_M`` above it: the same object reads the same wherever it lies,
and the bin itself reads 0 as seed 004's subtracted background does. Red and green are scaled
to [0, 1] (the seed's input scaling). One function makes the image for training and for
inference, so the two cannot drift apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from core import BinParams, RGBDFrame
from perception.geometry import box_footprint_mask

FloatArray = npt.NDArray[np.float64]
Image = npt.NDArray[np.float32]
HEIGHT_RANGE_M = 0.15  # height above the bin floor that reads 1 [m]


def bin_box(pick_bin: BinParams, frame: RGBDFrame) -> tuple[int, int, int, int]:
    """The pick bin's image box ``(u0, v0, u1, v1)`` [px], ``u1`` and ``v1`` exclusive: the image
    of its inner corners at floor and rim."""
    mask = box_footprint_mask(pick_bin.inner_corners(), frame.T_world_camera, frame.intrinsics)
    return mask_box(mask)


def mask_box(mask: npt.NDArray[np.bool_]) -> tuple[int, int, int, int]:
    """The box ``(u0, v0, u1, v1)`` [px] around ``mask``'s pixels (the whole image if none)."""
    vs, us = np.nonzero(mask)
    if len(us) == 0:
        return (0, 0, mask.shape[1], mask.shape[0])
    return (int(us.min()), int(vs.min()), int(us.max()) + 1, int(vs.max()) + 1)


def rgd(frame: RGBDFrame, background_depth: npt.NDArray[np.float32], box: tuple[int, int, int, int]) -> Image:
    """(h, w, 3) float32 red, green and height above the empty bin, each in [0, 1], of the image
    area ``box`` = ``(u0, v0, u1, v1)`` [px] (unknown depth reads as the floor)."""
    u0, v0, u1, v1 = box
    colour = frame.rgb[v0:v1, u0:u1, :2].astype(np.float32) / 255.0
    height = (background_depth[v0:v1, u0:u1] - frame.depth[v0:v1, u0:u1]) / HEIGHT_RANGE_M
    height = np.clip(np.nan_to_num(height, nan=0.0), 0.0, 1.0).astype(np.float32)
    return np.dstack([colour, height])


@dataclass(frozen=True)
class Window:
    """An image area ``(u0, v0)`` + ``(width, height)`` [px] seen at ``1 / scale`` resolution:
    frame pixel (u, v) is window pixel ((u - u0 + 0.5) / scale - 0.5, (v - v0 + 0.5) / scale - 0.5),
    pixel centres mapped as area averaging (``cv2.INTER_AREA``) maps them."""

    u0: int
    v0: int
    width: int
    height: int
    scale: float

    @classmethod
    def around(
        cls, box: tuple[int, int, int, int], image: tuple[int, int], multiple: int, scale: float
    ) -> Window:
        """The smallest window over ``box`` whose size is a multiple of ``multiple`` [px],
        centred on it and kept inside ``image`` = (width, height) where it fits."""
        u0, v0, u1, v1 = box
        w = min(-(-(u1 - u0) // multiple) * multiple, image[0] // multiple * multiple)
        h = min(-(-(v1 - v0) // multiple) * multiple, image[1] // multiple * multiple)
        left = int(np.clip((u0 + u1 - w) // 2, 0, image[0] - w))
        top = int(np.clip((v0 + v1 - h) // 2, 0, image[1] - h))
        return cls(left, top, w, h, scale)

    def box(self) -> tuple[int, int, int, int]:
        return (self.u0, self.v0, self.u0 + self.width, self.v0 + self.height)

    def image(self, frame: RGBDFrame, background_depth: npt.NDArray[np.float32]) -> Image:
        """(3, height / scale, width / scale) the window's RGD image, channels first."""
        full = rgd(frame, background_depth, self.box())
        size = (round(self.width / self.scale), round(self.height / self.scale))
        small = cv2.resize(full, size, interpolation=cv2.INTER_AREA) if self.scale != 1.0 else full
        return np.ascontiguousarray(small.transpose(2, 0, 1))

    def to_window(self, rects: FloatArray) -> FloatArray:
        """Frame rectangles (N, 5) in the window's pixels."""
        out = np.array(rects, dtype=np.float64).reshape(-1, 5)
        out[:, 0] = (out[:, 0] - self.u0 + 0.5) / self.scale - 0.5
        out[:, 1] = (out[:, 1] - self.v0 + 0.5) / self.scale - 0.5
        out[:, 2:4] /= self.scale
        return out

    def to_frame(self, rects: FloatArray) -> FloatArray:
        """Window rectangles (N, 5) in the frame's pixels."""
        out = np.array(rects, dtype=np.float64).reshape(-1, 5)
        out[:, 0] = (out[:, 0] + 0.5) * self.scale - 0.5 + self.u0
        out[:, 1] = (out[:, 1] + 0.5) * self.scale - 0.5 + self.v0
        out[:, 2:4] *= self.scale
        return out


def crop_transform(center: tuple[float, float], turn: float, side_px: float, out_px: int) -> FloatArray:
    """(2, 3) affine map from frame pixels to a square crop of ``out_px`` pixels showing
    ``side_px`` frame pixels around ``center``, turned by ``turn`` [rad] (the crop's x axis is
    the frame's direction ``turn``)."""
    k = out_px / side_px
    c, s = np.cos(turn), np.sin(turn)
    R = k * np.array([[c, s], [-s, c]])
    t = np.array([out_px / 2 - 0.5, out_px / 2 - 0.5]) - R @ np.asarray(center, dtype=np.float64)
    return np.hstack([R, t[:, None]])


def crop(full: Image, transform: FloatArray, out_px: int) -> Image:
    """(3, out_px, out_px) the RGD crop of ``full`` (H, W, 3) under ``transform`` (frame -> crop),
    channels first; outside the image reads 0."""
    out = cv2.warpAffine(full, transform, (out_px, out_px), flags=cv2.INTER_LINEAR, borderValue=(0, 0, 0))
    return np.ascontiguousarray(out.transpose(2, 0, 1))


def map_rects(rects: FloatArray, transform: FloatArray) -> FloatArray:
    """Rectangles (N, 5) under ``transform`` (2, 3), a similarity or a mirrored one: centres
    moved, sizes scaled, closing directions mapped."""
    out = np.array(rects, dtype=np.float64).reshape(-1, 5)
    A, t = transform[:, :2], transform[:, 2]
    k = float(np.sqrt(abs(np.linalg.det(A))))
    out[:, :2] = out[:, :2] @ A.T + t
    out[:, 2:4] *= k
    direction = np.stack([np.cos(out[:, 4]), np.sin(out[:, 4])], axis=1) @ A.T
    out[:, 4] = np.mod(np.arctan2(direction[:, 1], direction[:, 0]), np.pi)
    return out
