"""Weights files of the rectangle detectors (seeds 003 and 004): save, load and check.

A file holds the architecture's name, the state dict and the model card; a missing or
mismatched file fails when the detector is built (at startup), with the command that makes it,
never at the first pick. Loading needs no dataset and no network access.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import torch
from torch import nn

from perception import grpn, regression
from perception.model import ModelError, load_once

NetworkName = Literal["grpn", "regression"]
DATA = Path(__file__).parent / "data"
DEFAULT_DETECTOR_WEIGHTS: dict[str, Path] = {"grpn": DATA / "grpn.pt", "regression": DATA / "regression.pt"}
ARCHITECTURES: dict[str, str] = {"grpn": grpn.ARCHITECTURE, "regression": regression.ARCHITECTURE}


def build_network(name: NetworkName) -> nn.Module:
    """A freshly initialised network of detector ``name``."""
    return grpn.GraspProposalNet() if name == "grpn" else regression.GraspRegressionNet()


@dataclass(frozen=True)
class DetectorModel:
    """A loaded detector network (in eval mode) and its model card."""

    name: NetworkName
    net: nn.Module
    card: dict[str, Any]


def save_detector(path: Path, name: NetworkName, net: nn.Module, card: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"architecture": ARCHITECTURES[name], "state_dict": net.state_dict(), "card": card}, path)


def load_detector(name: NetworkName, path: Path | None = None) -> DetectorModel:
    """Load detector ``name``'s weights (default the shipped file).

    Raises:
        ModelError: The file is missing, unreadable, or of another architecture.
    """
    path = path or DEFAULT_DETECTOR_WEIGHTS[name]
    if not path.is_file():
        raise ModelError(
            f"{name} detector weights not found at {path} (train them with: cell train --model {name})"
        )
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several kinds for a corrupt file
        raise ModelError(f"cannot read {name} detector weights {path}: {exc}") from None
    want = ARCHITECTURES[name]
    if not isinstance(blob, dict) or blob.get("architecture") != want:
        found = blob.get("architecture") if isinstance(blob, dict) else type(blob).__name__
        raise ModelError(
            f"{path} holds {found!r}, not {want!r} weights (retrain with: cell train --model {name})"
        )
    net = build_network(name)
    try:
        net.load_state_dict(blob["state_dict"])
    except (RuntimeError, KeyError) as exc:
        raise ModelError(f"{path}: weights do not fit the {name} network: {exc}") from None
    net.eval()
    return DetectorModel(name, net, dict(blob.get("card", {})))


def load_detector_cached(name: NetworkName, path: Path | None = None) -> DetectorModel:
    """:func:`load_detector`, once per file version in a process (:func:`perception.model.load_once`)."""
    return load_once(name, path or DEFAULT_DETECTOR_WEIGHTS[name], lambda p: load_detector(name, p))
