"""``cell train``: seed 000's CNN on the sim grasp dataset, deterministic on the CPU.

Seed 000's recipe: cross-entropy over the two classes (the two-logit form of binary cross-entropy),
Adam at learning rate 0.001, 25 epochs. ``extras`` adds two changes that were tried and measured
(docs/scorer.md) and are off by default since they did not help on unseen objects: class weights
by inverse frequency, and augmentation with the parallel gripper's symmetries (a half turn, a
mirror across the closing line). Patches are standardised per channel with the training
split's statistics, stored with the weights. The epoch with the best validation accuracy is kept.
Beside the weights: a model card (JSON) and the learning curves (PNG).
"""

from __future__ import annotations

import json
import random
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import torch
from torch import nn

from perception.features import standardise
from perception.model import GraspCNN, save_model

EPOCHS, LEARNING_RATE, BATCH = 25, 1e-3, 64


@dataclass(frozen=True)
class Split:
    patches: npt.NDArray[np.float32]
    labels: npt.NDArray[np.int64]
    scene: npt.NDArray[np.int32]
    rank: npt.NDArray[np.int32]


def load_split(path: Path) -> Split:
    with np.load(path) as d:
        return Split(d["patches"].astype(np.float32), d["labels"].astype(np.int64), d["scene"], d["rank"])


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)  # noqa: NPY002 - torch and third-party code may draw from the legacy global state
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(1)  # one thread: bit-identical results from run to run


def symmetric(x: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """The gripper's symmetries, one drawn per patch: identity, half turn, mirror, both.

    Channels 4 and 5 are the normal's patch-frame x and y: a half turn negates both, the mirror
    across the closing line (rows reversed) negates y.
    """
    x = x.clone()
    turn = torch.rand(len(x), generator=generator) < 0.5
    mirror = torch.rand(len(x), generator=generator) < 0.5
    x[turn] = torch.flip(x[turn], dims=(2, 3))
    x[turn, 4:6] *= -1
    x[mirror] = torch.flip(x[mirror], dims=(2,))
    x[mirror, 5] *= -1
    return x


def _accuracy(net: GraspCNN, x: torch.Tensor, y: torch.Tensor) -> tuple[float, npt.NDArray[np.float64]]:
    net.eval()
    with torch.inference_mode():
        p = torch.softmax(net(x), dim=1)[:, 1].double().numpy()
    return float(((p > 0.5) == y.numpy().astype(bool)).mean()) if len(y) else float("nan"), p


def top_ranked_precision(split: Split, scores: npt.NDArray[np.float64]) -> float:
    """Per scene, the label of the highest-scored candidate; the mean over scenes."""
    hits = []
    for scene in np.unique(split.scene):
        idx = np.nonzero(split.scene == scene)[0]
        hits.append(split.labels[idx[np.argmax(scores[idx])]])
    return float(np.mean(hits)) if hits else float("nan")


def train(
    data: Path,
    out: Path,
    seed: int = 0,
    epochs: int = EPOCHS,
    on_epoch: Callable[[int, dict[str, float]], None] | None = None,
    extras: bool = False,
) -> dict[str, Any]:
    """Train on ``data``/{train,val,test}.npz; write ``out`` (weights), its card and curves.

    ``extras`` adds class weights and symmetry augmentation to seed 000's recipe; measured, they
    did not help (docs/scorer.md), so the default is the seed's recipe.
    """
    seed_everything(seed)
    train_s, val_s, test_s = (load_split(data / f"{name}.npz") for name in ("train", "val", "test"))
    mean = train_s.patches.mean(axis=(0, 2, 3)).astype(np.float32)
    mean[4:6] = 0.0  # the normal's patch-frame x and y: zero-mean by the gripper's symmetry
    std = (train_s.patches.std(axis=(0, 2, 3)) + 1e-6).astype(np.float32)

    def tensors(s: Split) -> tuple[torch.Tensor, torch.Tensor]:
        return torch.from_numpy(standardise(s.patches, mean, std)), torch.from_numpy(s.labels)

    (xt, yt), (xv, yv), (xs, ys) = tensors(train_s), tensors(val_s), tensors(test_s)
    net = GraspCNN()
    optimiser = torch.optim.Adam(net.parameters(), lr=LEARNING_RATE)
    counts = torch.bincount(yt, minlength=2).double().clamp(min=1)
    weights = (counts.sum() / (2 * counts)).float() if extras else None
    loss_fn = nn.CrossEntropyLoss(weight=weights)
    generator = torch.Generator().manual_seed(seed)
    curves: dict[str, list[float]] = {"train_loss": [], "train_acc": [], "val_acc": []}
    best: tuple[float, dict[str, torch.Tensor], int] = (-1.0, {}, 0)
    for epoch in range(1, epochs + 1):
        net.train()
        order = torch.randperm(len(xt), generator=generator)
        total = 0.0
        for start in range(0, len(order), BATCH):
            batch = order[start : start + BATCH]
            optimiser.zero_grad()
            x = symmetric(xt[batch], generator) if extras else xt[batch]
            loss = loss_fn(net(x), yt[batch])
            loss.backward()
            optimiser.step()
            total += float(loss.detach()) * len(batch)
        train_acc, _ = _accuracy(net, xt, yt)
        val_acc, _ = _accuracy(net, xv, yv)
        row = {"train_loss": total / max(len(xt), 1), "train_acc": train_acc, "val_acc": val_acc}
        for k, v in row.items():
            curves[k].append(v)
        if val_acc > best[0]:
            best = (val_acc, {k: v.clone() for k, v in net.state_dict().items()}, epoch)
        if on_epoch is not None:
            on_epoch(epoch, row)
    net.load_state_dict(best[1])
    test_acc, test_p = _accuracy(net, xs, ys)
    heuristic_top = -test_s.rank.astype(np.float64)  # the heuristic's order: lower rank is better
    card = {
        "architecture": "4 conv (16, 32, 32, 64; batch norm; max pool after 1, 2, 4) + 3 fc (128, 32, 2)",
        "input": "28 x 28 x 7: RGB, depth relative to the object's top, surface normals",
        "training": {
            "loss": "cross-entropy (2 classes)",
            "optimiser": "Adam",
            "learning_rate": LEARNING_RATE,
            "epochs": epochs,
            "batch": BATCH,
            "seed": seed,
            "kept_epoch": best[2],
        },
        "data": json.loads((data / "dataset.json").read_text()) if (data / "dataset.json").is_file() else {},
        "samples": {"train": len(yt), "val": len(yv), "test": len(ys)},
        "positive_rate": {
            "train": float(yt.float().mean()),
            "val": float(yv.float().mean()),
            "test": float(ys.float().mean()),
        },
        "val_accuracy": best[0],
        "test_accuracy": test_acc,
        "test_top_ranked_precision": {
            "cnn": top_ranked_precision(test_s, test_p),
            "heuristic": top_ranked_precision(test_s, heuristic_top),
        },
        "curves": curves,
    }
    card["data"].pop("config", None)
    save_model(out, net, mean, std, card)
    out.with_suffix(".json").write_text(json.dumps(card, indent=2), encoding="utf-8")
    lines = {"train": curves["train_acc"], "validation (unseen objects)": curves["val_acc"]}
    plot_learning_curves(out.with_suffix(".png"), curves["train_loss"], "training loss", lines, "accuracy")
    return card


def plot_learning_curves(
    path: Path, loss: list[float], loss_label: str, lines: dict[str, list[float]], metric_label: str
) -> None:
    """Two panels per epoch: the training loss, and ``lines`` (legend label -> values) of a metric."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    epochs = range(1, len(loss) + 1)
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.5))
    a.plot(epochs, loss)
    a.set_xlabel("epoch")
    a.set_ylabel(loss_label)
    for label, values in lines.items():
        b.plot(epochs, values, label=label)
    b.set_xlabel("epoch")
    b.set_ylabel(metric_label)
    b.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
