"""Seed 000's grasp classifier: 4 convolutional layers with batch normalisation and max pooling,
3 fully connected layers, 2 classes (fails, holds), on 28 x 28 x 7 patches.

Weights ship in ``perception/data/grasp_cnn.pt`` with their model card; the file holds the state
dict, the channel statistics used to standardise patches, and the architecture's version, so a
mismatched or missing file fails when the scorer is built, never at the first pick.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt
import torch
from torch import nn

from core.errors import CellError
from perception.features import CHANNELS, PATCH

ARCHITECTURE = "seed000-cnn-v1"
DEFAULT_WEIGHTS = Path(__file__).parent / "data" / "grasp_cnn.pt"


class ModelError(CellError):
    """Missing, unreadable or mismatched scorer weights."""


class GraspCNN(nn.Module):
    """conv 16 pool, conv 32 pool, conv 32, conv 64 pool (each with batch norm) -> fc 128, 32, 2.

    Pooling early keeps a frame's batch within the latency budget on one CPU core: about 3 M
    multiply-adds per patch, a frame's 20 candidates in about 2 ms.
    """

    def __init__(self) -> None:
        super().__init__()

        def block(c_in: int, c_out: int, pool: bool) -> list[nn.Module]:
            layers: list[nn.Module] = [nn.Conv2d(c_in, c_out, 3, padding=1), nn.BatchNorm2d(c_out), nn.ReLU()]
            return [*layers, nn.MaxPool2d(2)] if pool else layers

        self.features = nn.Sequential(
            *block(CHANNELS, 16, True), *block(16, 32, True), *block(32, 32, False), *block(32, 64, True)
        )
        side = PATCH // 8  # 28 -> 14 -> 7 -> 3
        self.classifier = nn.Sequential(
            nn.Flatten(),
            nn.Linear(64 * side * side, 128),
            nn.ReLU(),
            nn.Dropout(0.3),
            nn.Linear(128, 32),
            nn.ReLU(),
            nn.Linear(32, 2),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out: torch.Tensor = self.classifier(self.features(x))
        return out


@dataclass(frozen=True)
class TrainedModel:
    """A network, the patch statistics it was trained with, and its inference graph.

    ``infer`` is the network traced with TorchScript and optimised for inference (batch norm
    folded into the convolutions): a frame's batch runs about 3.5 x faster on one core than the
    eager module, with the same weights (scores agree to 1e-5, tested).
    """

    net: GraspCNN
    mean: npt.NDArray[np.float32]
    std: npt.NDArray[np.float32]
    card: dict[str, Any]
    infer: Any = None

    def success_probability(self, patches: npt.NDArray[np.float32]) -> npt.NDArray[np.float64]:
        """P(holds) for standardised patches (N, 7, 28, 28): one batched forward pass."""
        if len(patches) == 0:
            return np.zeros(0)
        with torch.inference_mode():
            logits = (self.infer or self.net)(torch.from_numpy(patches))
            probability: npt.NDArray[np.float64] = torch.softmax(logits, dim=1)[:, 1].double().numpy()
            return probability


def save_model(path: Path, net: GraspCNN, mean: np.ndarray, std: np.ndarray, card: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save(
        {
            "architecture": ARCHITECTURE,
            "state_dict": net.state_dict(),
            "mean": torch.as_tensor(mean, dtype=torch.float32),
            "std": torch.as_tensor(std, dtype=torch.float32),
            "card": card,
        },
        path,
    )


def load_model(path: Path = DEFAULT_WEIGHTS) -> TrainedModel:
    """Load scorer weights for inference.

    Raises:
        ModelError: The file is missing, not a pickcell model, or of another architecture.
    """
    if not path.is_file():
        raise ModelError(f"scorer weights not found at {path} (train them with: cell train)")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several kinds for a corrupt file
        raise ModelError(f"cannot read scorer weights {path}: {exc}") from None
    if not isinstance(blob, dict) or blob.get("architecture") != ARCHITECTURE:
        found = blob.get("architecture") if isinstance(blob, dict) else type(blob).__name__
        raise ModelError(f"{path} holds {found!r}, not {ARCHITECTURE!r} weights (retrain with: cell train)")
    net = GraspCNN()
    try:
        net.load_state_dict(blob["state_dict"])
    except (RuntimeError, KeyError) as exc:
        raise ModelError(f"{path}: weights do not fit the network: {exc}") from None
    net.eval()
    mean = blob["mean"].numpy().astype(np.float32)
    std = blob["std"].numpy().astype(np.float32)
    return TrainedModel(net, mean, std, dict(blob.get("card", {})), _inference_graph(net))


def _inference_graph(net: GraspCNN) -> Any:
    """TorchScript's inference graph of ``net``, or None (eager) where it cannot be built.

    TorchScript is deprecated in torch 2.13 (pinned here) in favour of ``torch.compile``, which
    needs a C compiler at run time; the deprecation warnings are silenced and any failure falls
    back to the eager module, which gives the same scores, slower.
    """
    try:
        with warnings.catch_warnings(), torch.inference_mode():
            warnings.simplefilter("ignore", DeprecationWarning)
            example = torch.zeros((8, CHANNELS, PATCH, PATCH))
            graph = torch.jit.optimize_for_inference(torch.jit.trace(net, example))
            for _ in range(3):  # TorchScript profiles its first runs: pay for them here, not per pick
                graph(example)
            return graph
    except Exception:  # a torch build without the JIT pieces: eager is correct, only slower
        return None


T = TypeVar("T")
_LOADED: dict[tuple[str, str, float], Any] = {}


def load_once(kind: str, path: Path, load: Callable[[Path], T]) -> T:
    """``load(path)``, once per file version in a process: the read-only network is shared by
    every detector that asks for it; a rewritten file, with a new modification time, is loaded
    afresh. ``kind`` keeps different loaders of one file apart."""
    key = (kind, str(path.resolve()), path.stat().st_mtime if path.is_file() else -1.0)
    if key not in _LOADED:
        _LOADED[key] = load(path)
    loaded: T = _LOADED[key]
    return loaded


def load_model_cached(path: Path = DEFAULT_WEIGHTS) -> TrainedModel:
    """:func:`load_model`, once per file version in a process (:func:`load_once`)."""
    return load_once("scorer", path, load_model)
