"""Seed 003's detector: a grasp region proposal network on rotated anchors (RRPN's idea, a small
backbone in place of VGG-16), trained from scratch on the cell's own sim grasps.

The input is the pick bin's RGD window at half resolution (:class:`perception.rgd.Window`). A
fully convolutional backbone of stride 4 (8 frame pixels) carries, at every cell, anchors at
``ANGLES`` (every 30 degrees, a half turn being the same grasp) times ``OPENINGS`` (two finger
spacings) with the fingers' width; per anchor the head gives an objectness logit and the box
deltas ``(dx, dy, dw, dh, dtheta)`` (RRPN's parameterisation: centre offsets in anchor widths,
log size ratios, the angle offset in units of the anchor step). Decoded boxes above the score
floor go through non-maximum suppression on rotated boxes; the best ``top_k`` are the output.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import torch
from torch import nn

from perception.rotated import angle_error, nms, pairwise_iou

FloatArray = npt.NDArray[np.float64]
ARCHITECTURE = "seed003-grpn-v2"  # v2: anchors on the cells' receptive-field centres
SCALE = 2.0  # the window is seen at half resolution
STRIDE = 4  # feature cell size in window pixels (8 frame pixels)
MULTIPLE = int(STRIDE * SCALE * 2)  # window sizes are multiples of this [frame px]
ANGLES = np.deg2rad(np.arange(0.0, 180.0, 30.0))  # anchor angles [rad]
ANGLE_STEP = float(np.deg2rad(30.0))
OPENINGS = (16.0, 26.0)  # anchor openings [window px] (32 and 52 frame px, about 40 and 65 mm)
FINGER = 9.0  # anchor finger width [window px]
ANCHORS = len(ANGLES) * len(OPENINGS)
POSITIVE_IOU, NEGATIVE_IOU = 0.4, 0.2  # anchor labelling (RRPN: 0.7 / 0.3, for larger boxes)
MAX_ANGLE = float(np.deg2rad(15.0))  # a positive anchor is this close in angle to its box


def _block(c_in: int, c_out: int, stride: int = 1, dilation: int = 1) -> list[nn.Module]:
    conv = nn.Conv2d(c_in, c_out, 3, stride=stride, padding=dilation, dilation=dilation, bias=False)
    return [conv, nn.BatchNorm2d(c_out), nn.ReLU()]


class GraspProposalNet(nn.Module):
    """conv 16, conv 32 /2, conv 48 /2, conv 48, conv 48 (dilated 2), each with batch norm ->
    head conv 48 -> 1 x 1 conv to 6 numbers per anchor. About 0.16 G multiply-adds for the
    UR5 cell's 136 x 176 window."""

    def __init__(self) -> None:
        super().__init__()
        self.backbone = nn.Sequential(
            *_block(3, 16),
            *_block(16, 32, 2),
            *_block(32, 48, 2),
            *_block(48, 48),
            *_block(48, 48, dilation=2),
        )
        self.head = nn.Sequential(nn.Conv2d(48, 48, 3, padding=1), nn.ReLU(), nn.Conv2d(48, ANCHORS * 6, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) -> (B, H/4 * W/4 * ANCHORS, 6): per anchor (row, column, angle, opening
        order, as :func:`anchors`) the logit and the five deltas."""
        out: torch.Tensor = self.head(self.backbone(x))
        b, _, h, w = out.shape
        return out.view(b, ANCHORS, 6, h, w).permute(0, 3, 4, 1, 2).reshape(b, h * w * ANCHORS, 6)


def feature_size(height: int, width: int) -> tuple[int, int]:
    """The feature map's (rows, columns) for a window image of ``height`` x ``width`` pixels."""
    return (-(-height // STRIDE), -(-width // STRIDE))


def anchors(rows: int, columns: int) -> FloatArray:
    """(rows * columns * ANCHORS, 5) anchor boxes in window pixels, in the head's order."""
    v, u = np.meshgrid(np.arange(rows), np.arange(columns), indexing="ij")
    # Two stride-2 convolutions (3 x 3, padding 1) centre feature cell c on window pixel 4 c.
    centres = np.stack([u.ravel() * STRIDE, v.ravel() * STRIDE], axis=1).astype(np.float64)
    shapes = np.array([(opening, FINGER, angle) for angle in ANGLES for opening in OPENINGS])
    out = np.empty((len(centres), ANCHORS, 5))
    out[:, :, :2] = centres[:, None, :]
    out[:, :, 2:] = shapes[None, :, :]
    return out.reshape(-1, 5)


def _wrap(angle: FloatArray) -> FloatArray:
    """Angle differences into [-pi/2, pi/2) (a half turn is the same grasp)."""
    out: FloatArray = np.mod(angle + np.pi / 2, np.pi) - np.pi / 2
    return out


def encode(anchor: FloatArray, box: FloatArray) -> FloatArray:
    """(N, 5) deltas that move ``anchor`` rows onto ``box`` rows."""
    return np.stack(
        [
            (box[:, 0] - anchor[:, 0]) / anchor[:, 2],
            (box[:, 1] - anchor[:, 1]) / anchor[:, 2],
            np.log(box[:, 2] / anchor[:, 2]),
            np.log(box[:, 3] / anchor[:, 3]),
            _wrap(box[:, 4] - anchor[:, 4]) / ANGLE_STEP,
        ],
        axis=1,
    )


def decode(anchor: FloatArray, delta: FloatArray) -> FloatArray:
    """(N, 5) boxes from ``anchor`` rows and their predicted deltas (sizes clipped to 4x)."""
    d = np.clip(delta, -4.0, 4.0)
    return np.stack(
        [
            anchor[:, 0] + d[:, 0] * anchor[:, 2],
            anchor[:, 1] + d[:, 1] * anchor[:, 2],
            anchor[:, 2] * np.exp(np.clip(d[:, 2], -1.4, 1.4)),
            anchor[:, 3] * np.exp(np.clip(d[:, 3], -1.4, 1.4)),
            np.mod(anchor[:, 4] + d[:, 4] * ANGLE_STEP, np.pi),
        ],
        axis=1,
    )


@dataclass(frozen=True)
class AnchorTargets:
    """Training targets of one image: per anchor 1 (grasp), 0 (no grasp) or -1 (ignored), and
    the deltas of the positives' boxes."""

    labels: npt.NDArray[np.int64]
    deltas: FloatArray  # (N, 5), zero where not positive


def assign(anchor: FloatArray, held: FloatArray, failed: FloatArray) -> AnchorTargets:
    """Label anchors against an image's held boxes (M, 5) and failed boxes (K, 5), window pixels.

    Positive: IoU >= ``POSITIVE_IOU`` with a held box within ``MAX_ANGLE``, and every held
    box's best such anchor; negative: IoU below ``NEGATIVE_IOU`` with every held box, or a
    positive-grade match of a failed box (it was tried and did not hold); the rest is ignored.
    """
    labels = np.zeros(len(anchor), dtype=np.int64)
    deltas = np.zeros((len(anchor), 5))
    best_iou = np.zeros(len(anchor))
    best_box = np.full(len(anchor), -1)
    for k, box in enumerate(held):
        # Misaligned anchors are negatives whatever their overlap (RRPN's rule): only the
        # aligned ones near the box need their IoU.
        near = _aligned_near(anchor, box)
        if len(near) == 0:
            continue
        overlap = pairwise_iou(anchor[near], box[None])[:, 0]
        better = overlap > best_iou[near]
        best_iou[near[better]] = overlap[better]
        best_box[near[better]] = k
        labels[near[overlap >= NEGATIVE_IOU]] = -1  # near misses are neither
        if overlap.max() > 0.0:  # the box's best anchor is positive, however poor
            top = near[int(np.argmax(overlap))]
            best_iou[top], best_box[top] = max(best_iou[top], POSITIVE_IOU), k
    positive = best_iou >= POSITIVE_IOU
    for box in failed:
        near = _aligned_near(anchor, box)
        if len(near):
            hit = near[pairwise_iou(anchor[near], box[None])[:, 0] >= POSITIVE_IOU]
            labels[hit[~positive[hit]]] = 0
    labels[positive] = 1
    if positive.any():
        deltas[positive] = encode(anchor[positive], held[best_box[positive]])
    return AnchorTargets(labels, deltas)


def _aligned_near(anchor: FloatArray, box: FloatArray) -> npt.NDArray[np.int64]:
    """Indices of the anchors within ``MAX_ANGLE`` of ``box`` whose centres are near enough to overlap it."""
    reach = (OPENINGS[-1] + box[2]) / 2
    near = (np.abs(anchor[:, :2] - box[:2]).max(axis=1) < reach) & (
        angle_error(anchor[:, 4], box[4]) <= MAX_ANGLE
    )
    out: npt.NDArray[np.int64] = np.nonzero(near)[0]
    return out


def propose(
    net: GraspProposalNet,
    image: npt.NDArray[np.float32],
    top_k: int,
    nms_iou: float = 0.3,
    min_score: float = 0.05,
    candidates: int = 300,
) -> tuple[FloatArray, FloatArray]:
    """The best ``top_k`` boxes (window pixels) of ``image`` (3, H, W) and their scores (P(grasp))
    after non-maximum suppression on rotated boxes; ``candidates`` best anchors enter it."""
    with torch.inference_mode():
        out = net(torch.from_numpy(image)[None])[0].double().numpy()
    score = 1.0 / (1.0 + np.exp(-out[:, 0]))
    rows, columns = feature_size(image.shape[1], image.shape[2])
    anchor = anchors(rows, columns)
    order = np.argsort(-score, kind="stable")[:candidates]
    order = order[score[order] >= min_score]
    boxes = decode(anchor[order], out[order, 1:])
    keep = nms(boxes, score[order], nms_iou, top_k)
    return boxes[keep], score[order][keep]
