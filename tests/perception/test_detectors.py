"""Seeds 003's and 004's detectors: anchors and deltas, the doubled-angle encoding, weights that
fail early, training that reproduces from its seed, and their rectangles through the pipeline."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from perception import grpn, regression
from perception.background import DepthBackground
from perception.detector_model import load_detector
from perception.detector_train import train_detector
from perception.model import ModelError
from perception.pipeline import GraspDetector, PerceptionParams
from perception.rect_data import FrameRecorder, load_scenes, save_background
from perception.rotated import angle_error
from perception.types import GraspRect, Reject
from perception.viz import SHORT
from tests.perception.synthetic import HAND, floor, frame, rect_mask, with_shape

BIN_BOX = (200, 120, 440, 360)  # (u0, v0, u1, v1) [px]: where the synthetic boxes lie


def test_a_grasp_and_its_half_turn_encode_the_same() -> None:
    rect = np.array([[100.0, 80.0, 50.0, 20.0, 0.4]])
    turned = rect.copy()
    turned[0, 4] += np.pi
    np.testing.assert_allclose(regression.encode(rect), regression.encode(turned), atol=1e-12)
    back = regression.decode(regression.encode(rect))
    np.testing.assert_allclose(back[:, :4], rect[:, :4])
    assert angle_error(back[0, 4], rect[0, 4]) == pytest.approx(0.0, abs=1e-12)
    # Labels are fractions of the 224-pixel crop (the seed's scaling).
    assert regression.encode(rect)[0, :4] == pytest.approx(rect[0, :4] / 224)


def test_anchor_deltas_round_trip_and_the_nearest_anchor_is_positive() -> None:
    anchor = grpn.anchors(*grpn.feature_size(64, 64))
    assert anchor.shape == (16 * 16 * grpn.ANCHORS, 5)
    box = np.array([[30.2, 21.7, 26.0, 8.0, np.deg2rad(62.0)]])
    near = np.argsort(np.abs(anchor[:, :2] - box[0, :2]).sum(axis=1))[: grpn.ANCHORS]
    deltas = grpn.encode(anchor[near], np.repeat(box, len(near), axis=0))
    np.testing.assert_allclose(
        grpn.decode(anchor[near], deltas)[:, :4], np.repeat(box, len(near), axis=0)[:, :4]
    )
    targets = grpn.assign(anchor, box, np.zeros((0, 5)))
    positive = np.nonzero(targets.labels == 1)[0]
    assert len(positive) >= 1
    assert (angle_error(anchor[positive, 4], box[0, 4]) <= grpn.MAX_ANGLE + 1e-9).all()
    np.testing.assert_allclose(
        grpn.decode(anchor[positive], targets.deltas[positive])[:, :2], box[:, :2].repeat(len(positive), 0)
    )
    # A tried box that failed makes its anchors negatives.
    failed = grpn.assign(anchor, np.zeros((0, 5)), box)
    assert (failed.labels[positive] == 0).all()


def synthetic_dataset(folder: Path, scenes: dict[str, int], seed: int = 0) -> Path:
    """Boxes on a floor, each held across its short side and failed along its long side."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    save_background(folder / "background.npz", [frame(floor(), i) for i in range(3)])
    for split, count in scenes.items():
        recorder = FrameRecorder(BIN_BOX)
        for k in range(count):
            depth, rects, held = floor(), [], []
            for j in range(3):
                centre = (250.0 + 70.0 * j, rng.uniform(170, 310))
                long, short, turn = rng.uniform(40, 60), rng.uniform(18, 30), rng.uniform(0, 180)
                depth = with_shape(depth, rect_mask(centre, (long, short), turn), 0.03)
                across = np.deg2rad(turn) + np.pi / 2
                rects += [
                    GraspRect(centre, across % np.pi, short + 8, 17.0, "test", j + 1),
                    GraspRect(centre, np.deg2rad(turn) % np.pi, long + 8, 17.0, "test", j + 1),
                ]
                held += [1, 0]
            recorder.add(k, frame(depth, k), rects, held)
        recorder.save(folder / f"{split}_frames.npz")
    return folder


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return synthetic_dataset(tmp_path_factory.mktemp("rects"), {"train": 6, "val": 2, "test": 2})


def test_scenes_and_their_rectangles_read_back(dataset: Path) -> None:
    scenes = load_scenes(dataset / "train_frames.npz")
    assert len(scenes.frames) == 6 and scenes.bin_box == BIN_BOX
    assert scenes.rects.shape == (36, 5) and scenes.held.sum() == 18
    assert scenes.positives(0).shape == (3, 5)
    with pytest.raises(FileNotFoundError, match="cell dataset"):
        load_scenes(dataset / "nothing.npz")


@pytest.mark.parametrize("model", ["grpn", "regression"])
def test_training_reproduces_from_its_seed(dataset: Path, tmp_path: Path, model: str) -> None:
    a = train_detector(model, dataset, tmp_path / "a.pt", seed=5, epochs=2)  # type: ignore[arg-type]
    b = train_detector(model, dataset, tmp_path / "b.pt", seed=5, epochs=2)  # type: ignore[arg-type]
    assert a["curves"] == b["curves"]
    wa, wb = torch.load(tmp_path / "a.pt")["state_dict"], torch.load(tmp_path / "b.pt")["state_dict"]
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    assert (tmp_path / "a.json").is_file() and (tmp_path / "a.png").is_file()
    assert a["scenes"] == {"train": 6, "val": 2, "test": 2} and a["test_scenes"] == 2
    c = train_detector(model, dataset, tmp_path / "c.pt", seed=6, epochs=2)  # type: ignore[arg-type]
    assert c["curves"] != a["curves"]


def test_missing_or_foreign_weights_fail_when_the_detector_is_built(tmp_path: Path) -> None:
    background = DepthBackground([frame(floor())])
    for name in ("grpn", "regression"):
        params = PerceptionParams(detector=name, detector_weights=str(tmp_path / "none.pt"))
        with pytest.raises(ModelError, match=f"cell train --model {name}"):
            GraspDetector(params, background, HAND)
    foreign = tmp_path / "foreign.pt"
    torch.save({"architecture": "seed000-cnn-v1", "state_dict": {}}, foreign)
    with pytest.raises(ModelError, match="not 'seed003-grpn-v2'"):
        load_detector("grpn", foreign)
    # The analytic pipeline needs no network.
    assert GraspDetector(PerceptionParams(scorer="heuristic"), background, HAND).rect_detector is None


@pytest.mark.parametrize("model", ["grpn", "regression"])
def test_a_detectors_rectangles_take_the_pipelines_road(dataset: Path, tmp_path: Path, model: str) -> None:
    weights = tmp_path / f"{model}.pt"
    train_detector(model, dataset, weights, seed=0, epochs=1)  # type: ignore[arg-type]
    params = PerceptionParams(scorer="heuristic", detector=model, detector_weights=str(weights))
    detector = GraspDetector(params, DepthBackground([frame(floor())]), HAND)
    detector.roi = rect_mask((320, 240), (240, 240), 0.0)
    scene = load_scenes(dataset / "test_frames.npz").frames[0]
    result = detector.detect(scene)
    proposed = result.grasps + [r for r in result.rejected]
    assert proposed, result.reason
    sources = {g.rect.source for g in result.grasps} | {r.rect.source for r in result.rejected}
    assert sources == {model}
    kinds = {r.reason for r in result.rejected}
    assert kinds <= set(Reject)
    assert result.reason or all(g.rect.region in {r.label for r in result.regions} for g in result.grasps)
    assert "candidates" in result.timings_ms and "second_pass" in result.timings_ms


def test_every_rejection_reason_has_its_label_in_the_pictures() -> None:
    assert set(SHORT) == {reason.value for reason in Reject}
