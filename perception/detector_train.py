"""``cell train --model grpn|regression``: seeds 003's and 004's detectors, trained from scratch on
the cell's own sim grasps (``cell dataset``), deterministic on the CPU.

No Cornell data and no pretrained weights can be downloaded here, so both networks start from
random weights, sized for a 2-core machine (docs/detectors.md). The held rectangles of a scene
are its positives (Cornell's hand-drawn ones for the seeds), the failed ones hard negatives.

- **grpn** (seed 003): the pick bin's RGD window at half resolution; augmentation as the seed's
  (a mirror, illumination) plus a turn by any angle; anchors labelled by
  :func:`perception.grpn.assign`; loss: binary cross-entropy on objectness (mean over the
  positives plus mean over the negatives) and smooth L1 on the positives' deltas.
- **regression** (seed 004): a 224 x 224 crop per object region, labelled with the region's
  first held rectangle (the seed's "first positive label", which avoids averaging grasps);
  augmented by turns and shifts (the seed's translation and rotation); loss: mean squared error
  on the six scaled outputs; learning rate decayed by 0.8 every three epochs (the seed's schedule).

The epoch with the best validation rectangle metric (top-ranked rectangle per scene, unseen
objects) is kept. Beside the weights: a model card (JSON) and learning curves (PNG).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
import torch
from torch import nn

from perception import grpn, regression
from perception.background import BackgroundModel, make_background
from perception.detector_model import NetworkName, build_network, save_detector
from perception.pipeline import PerceptionParams, object_regions
from perception.rect_data import SceneSet, load_background, load_scenes
from perception.rgd import Image, Window, crop_transform, map_rects, rgd
from perception.rotated import matches
from perception.train import plot_learning_curves, seed_everything

FloatArray = npt.NDArray[np.float64]
EPOCHS: dict[str, int] = {"grpn": 30, "regression": 24}
LEARNING_RATE, BATCH = 1e-3, {"grpn": 8, "regression": 32}
SHIFT_PX = 8.0  # regression: crop centres jitter this far from the region's centroid [frame px]


@dataclass(frozen=True)
class WindowSet:
    """A split for the GRPN: window images (3, H, W), held and failed boxes in window pixels."""

    images: list[Image]
    held: list[FloatArray]
    failed: list[FloatArray]


@dataclass(frozen=True)
class CropSet:
    """A split for the regression: per scene the window's full-resolution RGD (h, w, 3) and its
    origin, and per sample (scene, crop centre [frame px], label rectangle [frame px])."""

    fulls: list[npt.NDArray[np.float16]]
    origin: tuple[int, int]
    scene: list[int]
    centres: list[tuple[float, float]]
    labels: FloatArray  # (N, 5)
    scenes: SceneSet


def windows(scenes: SceneSet, background: BackgroundModel) -> WindowSet:
    frame0 = scenes.frames[0]
    size = (frame0.intrinsics.width, frame0.intrinsics.height)
    window = Window.around(scenes.bin_box, size, grpn.MULTIPLE, grpn.SCALE)
    images, held, failed = [], [], []
    for i, frame in enumerate(scenes.frames):
        images.append(window.image(frame, background.depth))
        mine = scenes.rect_scene == i
        held.append(window.to_window(scenes.rects[mine & scenes.held]))
        failed.append(window.to_window(scenes.rects[mine & ~scenes.held]))
    return WindowSet(images, held, failed)


def crops(scenes: SceneSet, background: BackgroundModel, params: PerceptionParams) -> CropSet:
    """One sample per object region with a held rectangle centred on it (the first such), the
    highest region of each scene first, as the cell takes them. Regions are found inside the
    pick bin's image box (the cell looks inside the bin's outline, nearly the same area)."""
    box = scenes.bin_box
    frame0 = scenes.frames[0]
    roi = np.zeros((frame0.intrinsics.height, frame0.intrinsics.width), bool)
    roi[box[1] : box[3], box[0] : box[2]] = True
    fulls, scene, centres, labels = [], [], [], []
    for i, frame in enumerate(scenes.frames):
        fulls.append(rgd(frame, background.depth, box).astype(np.float16))
        regions, label_image, _ = object_regions(frame, background, params, roi)
        mine = np.nonzero((scenes.rect_scene == i) & scenes.held)[0]
        on = {int(label_image[round(r[1]), round(r[0])]): r for r in scenes.rects[mine[::-1]].tolist()}
        for region in sorted(regions, key=lambda r: -r.height):
            if region.label in on:
                scene.append(i)
                centres.append(region.centroid)
                labels.append(on[region.label])
    return CropSet(fulls, (box[0], box[1]), scene, centres, np.array(labels).reshape(-1, 5), scenes)


def _turn_about(centre: tuple[float, float], angle: float, mirror: bool, shift: FloatArray) -> FloatArray:
    """(2, 3) a turn by ``angle`` (after a mirror of the x axis) about ``centre``, then ``shift``."""
    c, s = np.cos(angle), np.sin(angle)
    A = np.array([[c, -s], [s, c]]) @ np.diag([-1.0 if mirror else 1.0, 1.0])
    t = np.asarray(centre) - A @ np.asarray(centre) + shift
    return np.hstack([A, t[:, None]])


def _augmented_window(
    image: Image, held: FloatArray, failed: FloatArray, rng: np.random.Generator
) -> tuple[Image, FloatArray, FloatArray]:
    _, h, w = image.shape
    M = _turn_about(
        ((w - 1) / 2, (h - 1) / 2), rng.uniform(0, 2 * np.pi), bool(rng.random() < 0.5), rng.uniform(-4, 4, 2)
    )
    warped = cv2.warpAffine(
        image.transpose(1, 2, 0), M, (w, h), flags=cv2.INTER_LINEAR, borderValue=(0, 0, 0)
    )
    warped[..., :2] = np.clip(warped[..., :2] * rng.uniform(0.8, 1.2), 0.0, 1.0)

    def inside(rects: FloatArray) -> FloatArray:
        moved = map_rects(rects, M)
        keep = (moved[:, 0] >= 0) & (moved[:, 0] < w) & (moved[:, 1] >= 0) & (moved[:, 1] < h)
        return moved[keep]

    return np.ascontiguousarray(warped.transpose(2, 0, 1)), inside(held), inside(failed)


def _grpn_loss(net: nn.Module, batch: list[tuple[Image, FloatArray, FloatArray]]) -> torch.Tensor:
    x = torch.from_numpy(np.stack([b[0] for b in batch]))
    out = net(x)  # (B, N, 6)
    rows, columns = grpn.feature_size(x.shape[2], x.shape[3])
    anchor = grpn.anchors(rows, columns)
    targets = [grpn.assign(anchor, held, failed) for _, held, failed in batch]
    labels = torch.from_numpy(np.stack([t.labels for t in targets]))
    deltas = torch.from_numpy(np.stack([t.deltas for t in targets])).float()
    bce = nn.functional.binary_cross_entropy_with_logits(out[..., 0], (labels == 1).float(), reduction="none")
    pos, neg = labels == 1, labels == 0
    loss = bce[neg].mean() if neg.any() else out.sum() * 0.0
    if pos.any():
        loss = loss + bce[pos].mean()
        loss = loss + nn.functional.smooth_l1_loss(out[..., 1:][pos], deltas[pos], beta=1.0 / 9.0)
    return loss


def _crop_batch(
    data: CropSet, index: npt.NDArray[np.int64], rng: np.random.Generator | None
) -> tuple[torch.Tensor, torch.Tensor]:
    images, targets = [], []
    for i in index.tolist():
        full = data.fulls[data.scene[i]].astype(np.float32)
        u, v = data.centres[i]
        centre = (u - data.origin[0], v - data.origin[1])
        turn = 0.0
        if rng is not None:
            centre = (
                centre[0] + rng.uniform(-SHIFT_PX, SHIFT_PX),
                centre[1] + rng.uniform(-SHIFT_PX, SHIFT_PX),
            )
            turn = rng.uniform(0, 2 * np.pi)
            full[..., :2] = np.clip(full[..., :2] * rng.uniform(0.8, 1.2), 0.0, 1.0)
        image, transform = regression.crop_at(full, centre, turn)
        label = data.labels[i].copy()
        label[:2] -= data.origin
        images.append(image)
        targets.append(regression.encode(map_rects(label, transform))[0])
    return torch.from_numpy(np.stack(images)), torch.from_numpy(np.stack(targets)).float()


def grpn_scene_hits(net: nn.Module, data: WindowSet) -> npt.NDArray[np.bool_]:
    """Per scene: does the top-ranked proposal meet the rectangle metric against its held boxes?"""
    net.eval()
    hits = []
    for image, held in zip(data.images, data.held, strict=True):
        boxes, _ = grpn.propose(net, image, top_k=1)  # type: ignore[arg-type]
        hits.append(bool(len(boxes)) and bool(matches(boxes[:1], held)[0]))
    return np.array(hits)


def regression_hits(net: nn.Module, data: CropSet) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    """Per crop (one per object region), and per scene for its highest region's crop: does the
    regressed rectangle meet the rectangle metric against the scene's held rectangles?"""
    net.eval()
    scenes = data.scenes
    crop_hits = np.zeros(len(data.scene), dtype=bool)
    for start in range(0, len(data.scene), 64):
        index = np.arange(start, min(start + 64, len(data.scene)))
        x, _ = _crop_batch(data, index, None)
        with torch.inference_mode():
            out = net(x).double().numpy()
        for i, rect in zip(index.tolist(), regression.decode(out), strict=True):
            u, v = data.centres[i]
            centre = (u - data.origin[0], v - data.origin[1])
            transform = crop_transform(centre, 0.0, regression.CROP_SIDE_PX, regression.INPUT_PX)
            frame_rect = regression.from_crop(rect, transform, data.origin)
            crop_hits[i] = bool(matches(frame_rect, scenes.positives(data.scene[i]))[0])
    # Per scene, its first crop (the highest region's); a scene without one is a miss, as a GRPN
    # scene without a proposal is.
    first: dict[int, int] = {}
    for i, s in enumerate(data.scene):
        first.setdefault(s, i)
    scene_hits = np.array(
        [bool(crop_hits[first[s]]) if s in first else False for s in range(len(scenes.frames))]
    )
    return crop_hits, scene_hits


def train_detector(
    model: NetworkName,
    data: Path,
    out: Path,
    seed: int = 0,
    epochs: int | None = None,
    on_epoch: Callable[[int, dict[str, float]], None] | None = None,
    params: PerceptionParams | None = None,
) -> dict[str, Any]:
    """Train detector ``model`` on ``data`` (``cell dataset``'s folder); write ``out``, its card
    (``.json``) and learning curves (``.png``); return the card."""
    seed_everything(seed)
    params = params or PerceptionParams()
    epochs = epochs or EPOCHS[model]
    background = make_background(load_background(data / "background.npz"), params.background)
    splits = {name: load_scenes(data / f"{name}_frames.npz") for name in ("train", "val", "test")}
    rng = np.random.default_rng(seed)
    net = build_network(model)
    optimiser = torch.optim.Adam(net.parameters(), lr=LEARNING_RATE)
    schedule = torch.optim.lr_scheduler.StepLR(optimiser, 3, 0.8) if model == "regression" else None
    if model == "grpn":
        sets: dict[str, Any] = {k: windows(v, background) for k, v in splits.items()}
        samples = len(sets["train"].images)
    else:
        sets = {k: crops(v, background, params) for k, v in splits.items()}
        samples = len(sets["train"].scene)
    if samples == 0:
        raise ValueError(f"{data}: no training samples for the {model} detector")
    curves: dict[str, list[float]] = {"train_loss": [], "val_metric": []}
    best: tuple[float, dict[str, torch.Tensor], int] = (-1.0, {}, 0)
    started = time.perf_counter()
    for epoch in range(1, epochs + 1):
        net.train()
        order = rng.permutation(samples)
        total = 0.0
        for start in range(0, samples, BATCH[model]):
            index = order[start : start + BATCH[model]]
            optimiser.zero_grad()
            if model == "grpn":
                t = sets["train"]
                loss = _grpn_loss(
                    net, [_augmented_window(t.images[i], t.held[i], t.failed[i], rng) for i in index]
                )
            else:
                x, y = _crop_batch(sets["train"], index, rng)
                loss = nn.functional.mse_loss(net(x), y)
            loss.backward()
            optimiser.step()
            total += float(loss.detach()) * len(index)
        if schedule is not None:
            schedule.step()
        val = _scene_metric(model, net, sets["val"])
        row = {"train_loss": total / samples, "val_metric": val}
        for k, v in row.items():
            curves[k].append(v)
        if val > best[0] or (epoch == epochs and not best[1]):  # no validation scene: the last epoch
            best = (val, {k: v.clone() for k, v in net.state_dict().items()}, epoch)
        if on_epoch is not None:
            on_epoch(epoch, row)
    net.load_state_dict(best[1])
    card = _card(model, net, sets, splits, data, seed, epochs, best, curves, time.perf_counter() - started)
    save_detector(out, model, net, card)
    out.with_suffix(".json").write_text(json.dumps(card, indent=2), encoding="utf-8")
    plot_learning_curves(
        out.with_suffix(".png"),
        curves["train_loss"],
        f"{model} training loss",
        {"validation (unseen objects)": curves["val_metric"]},
        "rectangle metric, top-ranked per scene",
    )
    return card


def _hits(
    model: NetworkName, net: nn.Module, data: Any
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_] | None]:
    """Per scene whether the top rectangle meets the metric, and per crop (regression; else None)."""
    if model == "grpn":
        return grpn_scene_hits(net, data), None
    crop_hits, scene_hits = regression_hits(net, data)
    return scene_hits, crop_hits


def _scene_metric(model: NetworkName, net: nn.Module, data: Any) -> float:
    hits, _ = _hits(model, net, data)
    return float(hits.mean()) if len(hits) else float("nan")


def _card(
    model: NetworkName,
    net: nn.Module,
    sets: dict[str, Any],
    splits: dict[str, SceneSet],
    data: Path,
    seed: int,
    epochs: int,
    best: tuple[float, dict[str, torch.Tensor], int],
    curves: dict[str, list[float]],
    seconds: float,
) -> dict[str, Any]:
    scene_hits, crop_hits = _hits(model, net, sets["test"])
    card: dict[str, Any] = {
        "model": model,
        "seed_paper": "003 (GRPN, rotated anchors)" if model == "grpn" else "004 (rectangle regression)",
        "architecture": " ".join((net.__doc__ or "").split("\n\n")[0].split()),
        "pretrained": "none: from scratch (no Cornell data, no ImageNet weights can be downloaded here)",
        "training": {
            "optimiser": "Adam",
            "learning_rate": LEARNING_RATE,
            "schedule": "x0.8 every 3 epochs" if model == "regression" else "constant",
            "epochs": epochs,
            "batch": BATCH[model],
            "seed": seed,
            "kept_epoch": best[2],
            "seconds": round(seconds, 1),
        },
        "data": str(data),
        "scenes": {k: len(v.frames) for k, v in splits.items()},
        "positives": {k: int(v.held.sum()) for k, v in splits.items()},
        "metric": "IoU > 0.25 and angle error < 30 deg against any held rectangle of the scene",
        "val_scene_metric": best[0],
        "test_scene_metric": float(scene_hits.mean()) if len(scene_hits) else None,
        "test_scenes": len(scene_hits),
        "test_scene_hits": int(scene_hits.sum()),
        "curves": curves,
    }
    if crop_hits is not None:
        card["samples"] = {k: len(v.scene) for k, v in sets.items()}
        card["test_crop_metric"] = float(crop_hits.mean()) if len(crop_hits) else None
        card["test_crops"] = len(crop_hits)
    return card
