"""Seed 004's detector: one grasp rectangle regressed from a 224 x 224 RGD crop by an AlexNet-like
CNN (Redmon and Angelova's single-grasp regression, as seed 004 reproduced it on Baxter).

Seed 004 crops one object's image after background subtraction; in a bin of several objects the
cell's own background subtraction gives the object regions, and each of the highest ``regions``
gets its crop: ``CROP_SIDE_PX`` frame pixels around the region's centroid, scaled to 224. The
network's six outputs are the seed's: the rectangle's centre, opening and finger width as
fractions of the crop (labels scaled by 224) and the orientation as ``sin 2 theta`` and
``cos 2 theta`` (a grasp and its half turn are one grasp, so the angle is doubled).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import torch
from torch import nn

from perception.rgd import Image, crop, crop_transform, map_rects

FloatArray = npt.NDArray[np.float64]
ARCHITECTURE = "seed004-regression-v2"  # v2: dropout before the output layer only
INPUT_PX = 224  # the seed's crop
CROP_SIDE_PX = 112.0  # frame pixels the crop shows (about 15 cm at the UR5 cell's bin)


class GraspRegressionNet(nn.Module):
    """AlexNet's shape at a third of its width: conv 11x11/4 (24), pool, conv 5x5 (48), pool, conv
    3x3 (64, 64, 48), pool, each conv with batch norm (trained from scratch, no ImageNet start)
    -> fc 256, 256 -> dropout 0.5 -> 6. About 64 M multiply-adds per crop.

    Dropout feeds the linear output layer only: dropout before a ReLU layer (AlexNet's place)
    shifts a regression's mean between training and inference (measured: the regressed centres
    sat 7-10 frame pixels up and left of their labels on every split)."""

    def __init__(self) -> None:
        super().__init__()

        def conv(c_in: int, c_out: int, k: int, stride: int = 1) -> list[nn.Module]:
            return [
                nn.Conv2d(c_in, c_out, k, stride=stride, padding=k // 2, bias=False),
                nn.BatchNorm2d(c_out),
                nn.ReLU(),
            ]

        self.features = nn.Sequential(
            *conv(3, 24, 11, 4),
            nn.MaxPool2d(3, 2),
            *conv(24, 48, 5),
            nn.MaxPool2d(3, 2),
            *conv(48, 64, 3),
            *conv(64, 64, 3),
            *conv(64, 48, 3),
            nn.MaxPool2d(3, 2),
        )
        self.regressor = nn.Sequential(
            nn.Flatten(),
            nn.Linear(48 * 6 * 6, 256),
            nn.ReLU(),
            nn.Linear(256, 256),
            nn.ReLU(),
            nn.Dropout(0.5),
            nn.Linear(256, 6),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out: torch.Tensor = self.regressor(self.features(x))
        return out


def encode(rects: FloatArray) -> FloatArray:
    """(N, 6) targets of crop rectangles (N, 5) [crop px]: centre and sizes / 224, sin and cos of 2 theta."""
    r = np.asarray(rects, dtype=np.float64).reshape(-1, 5)
    return np.column_stack([r[:, :4] / INPUT_PX, np.sin(2 * r[:, 4]), np.cos(2 * r[:, 4])])


def decode(out: FloatArray) -> FloatArray:
    """(N, 5) crop rectangles [crop px] from the network's (N, 6) outputs."""
    o = np.asarray(out, dtype=np.float64).reshape(-1, 6)
    angle = np.mod(np.arctan2(o[:, 4], o[:, 5]) / 2, np.pi)
    sizes = np.maximum(o[:, 2:4], 1.0 / INPUT_PX)
    return np.column_stack([o[:, :2] * INPUT_PX, sizes * INPUT_PX, angle])


def crop_at(full: Image, centre: tuple[float, float], turn: float = 0.0) -> tuple[Image, FloatArray]:
    """The network's crop (3, 224, 224) of the RGD image ``full`` (H, W, 3) around ``centre``
    [frame px], turned by ``turn`` [rad], and its frame -> crop transform (2, 3)."""
    transform = crop_transform(centre, turn, CROP_SIDE_PX, INPUT_PX)
    return crop(full, transform, INPUT_PX), transform


def regress(
    net: GraspRegressionNet, full: Image, origin: tuple[int, int], centres: list[tuple[float, float]]
) -> FloatArray:
    """One rectangle per centre [frame px], (N, 5) in frame pixels, from one batched pass;
    ``full`` is the RGD image of the frame area whose top-left pixel is ``origin`` (u0, v0)."""
    if not centres:
        return np.zeros((0, 5))
    crops, transforms = [], []
    for u, v in centres:
        image, transform = crop_at(full, (u - origin[0], v - origin[1]))
        crops.append(image)
        transforms.append(transform)
    with torch.inference_mode():
        out = net(torch.from_numpy(np.stack(crops))).double().numpy()
    return np.vstack([from_crop(rect, t, origin) for rect, t in zip(decode(out), transforms, strict=True)])


def from_crop(rect: FloatArray, transform: FloatArray, origin: tuple[int, int]) -> FloatArray:
    """(1, 5) a crop rectangle [crop px] in frame pixels: ``transform`` maps the image whose
    top-left pixel is ``origin`` (u0, v0) to the crop."""
    inverse = np.linalg.inv(np.vstack([transform, [0.0, 0.0, 1.0]]))[:2]
    frame = map_rects(rect, inverse)
    frame[:, :2] += origin
    return frame
