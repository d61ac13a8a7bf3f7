"""Seed 000's patches and CNN scorer: patch geometry, weights that fail early, deterministic training."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from perception.background import DepthBackground
from perception.features import CHANNELS, PATCH, grasp_patches
from perception.model import DEFAULT_WEIGHTS, ModelError, load_model
from perception.pipeline import GraspDetector, PerceptionParams, make_scorer
from perception.train import train
from perception.types import GraspRect
from tests.perception.synthetic import HAND, floor, frame, rect_mask, with_shape


def box_scene() -> tuple[object, dict]:
    depth = with_shape(floor(), rect_mask((320, 240), (40, 24), 0.0), 0.03)
    f = frame(depth)
    detector = GraspDetector(PerceptionParams(), DepthBackground([frame(floor())]), HAND)
    return f, {r.label: r for r in detector.detect(f).regions}


def test_a_patch_is_aligned_with_its_rectangle() -> None:
    f, regions = box_scene()
    (label,) = regions
    # Closing along v, across the box's 24 px; the patch spans 1.25 x 32 = 40 px of it.
    across = GraspRect((320.0, 240.0), np.pi / 2, 32.0, 10.0, "test", label)
    turned = GraspRect((320.0, 240.0), 3 * np.pi / 2, 32.0, 10.0, "test", label)
    patches = grasp_patches(f, [across, turned], regions)  # type: ignore[arg-type]
    assert patches.shape == (2, CHANNELS, PATCH, PATCH) and patches.dtype == np.float32
    depth = patches[0, 3]
    # The box top (relative depth 0) fills the middle; the floor 3 cm below shows at the ends.
    assert abs(depth[PATCH // 2, PATCH // 2]) < 1e-3
    assert depth[PATCH // 2, 0] == pytest.approx(0.03, abs=2e-3)
    # A half turn turns the pixels, and the normals (in the patch's axes) with them.
    flipped = patches[0][:, ::-1, ::-1].copy()
    flipped[4:6] *= -1
    np.testing.assert_allclose(patches[1], flipped, atol=1e-5)
    normals = patches[0, 4:7]
    np.testing.assert_allclose(np.linalg.norm(normals, axis=0), 1.0, atol=1e-5)


def test_missing_or_foreign_weights_fail_when_the_scorer_is_built(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="not found"):
        make_scorer(PerceptionParams(scorer="cnn", scorer_weights=str(tmp_path / "none.pt")))
    foreign = tmp_path / "foreign.pt"
    torch.save({"architecture": "resnet", "state_dict": {}}, foreign)
    with pytest.raises(ModelError, match="not 'seed000-cnn-v1'"):
        load_model(foreign)


def test_training_is_deterministic_and_writes_weights_card_and_curves(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    data = tmp_path / "data"
    data.mkdir()
    for split, n in (("train", 96), ("val", 32), ("test", 32)):
        labels = rng.integers(0, 2, n)
        patches = rng.normal(size=(n, CHANNELS, PATCH, PATCH)).astype(np.float16)
        patches[:, 3] += labels[:, None, None] * 1.5  # a learnable signal in the depth channel
        np.savez_compressed(
            data / f"{split}.npz",
            patches=patches,
            labels=labels.astype(np.uint8),
            scene=(np.arange(n) // 8).astype(np.int32),
            source=np.zeros(n, np.int8),
            rank=np.arange(n) % 8,
        )
    (data / "dataset.json").write_text(json.dumps({"splits": {}}))
    a = train(data, tmp_path / "a.pt", seed=3, epochs=3)
    b = train(data, tmp_path / "b.pt", seed=3, epochs=3)
    assert a["curves"] == b["curves"] and a["test_accuracy"] > 0.8
    wa, wb = torch.load(tmp_path / "a.pt")["state_dict"], torch.load(tmp_path / "b.pt")["state_dict"]
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    assert (tmp_path / "a.json").is_file() and (tmp_path / "a.png").is_file()
    model = load_model(tmp_path / "a.pt")
    assert model.card["samples"] == {"train": 96, "val": 32, "test": 32}


def test_the_shipped_weights_score_a_frame_in_one_batch() -> None:
    if not DEFAULT_WEIGHTS.is_file():
        pytest.fail(f"{DEFAULT_WEIGHTS} is not shipped (cell train writes it)")
    f, regions = box_scene()
    (label,) = regions
    rects = [GraspRect((320.0, 240.0), a, 32.0, 10.0, "test", label) for a in np.linspace(0, np.pi, 6)]
    scorer = make_scorer(PerceptionParams(scorer="cnn"))
    scores = scorer.score(f, rects, regions)  # type: ignore[arg-type]
    assert scores.shape == (6,) and ((scores >= 0) & (scores <= 1)).all()
    blended = make_scorer(PerceptionParams(scorer="cnn+heuristic")).score(f, rects, regions)  # type: ignore[arg-type]
    assert not np.allclose(blended, scores)


def test_the_optimised_inference_graph_scores_as_the_trained_network() -> None:
    model = load_model()
    for n in (1, 17, 40):
        x = np.random.default_rng(n).normal(size=(n, CHANNELS, PATCH, PATCH)).astype(np.float32)
        with torch.inference_mode():
            eager = torch.softmax(model.net(torch.from_numpy(x)), 1)[:, 1].double().numpy()
        np.testing.assert_allclose(model.success_probability(x), eager, atol=1e-5)


def test_the_network_reranks_the_heuristics_best_of_the_highest_regions_only() -> None:
    """Two boxes, the taller first: the network scores two grasps of the taller (per_region=2);
    its other grasps rank after those, and the lower box keeps the heuristic's scores."""
    tall, low = rect_mask((250, 240), (40, 24), 0.0), rect_mask((400, 240), (40, 24), 0.0)
    depth = with_shape(with_shape(floor(), tall, 0.05), low, 0.03)
    f = frame(depth)
    params = PerceptionParams(scorer="cnn", cnn_regions=1, cnn_per_region=2)
    detector = GraspDetector(params, DepthBackground([frame(floor())]), HAND)
    regions = {r.label: r for r in detector.detect(f).regions}
    top, other = sorted(regions, key=lambda label: -regions[label].height)
    rects = [GraspRect((250.0 + dx, 240.0), np.pi / 2, 32.0, 10.0, "test", top) for dx in (-8, -4, 0, 4, 8)]
    rects += [GraspRect((400.0 + dx, 240.0), np.pi / 2, 32.0, 10.0, "test", other) for dx in (-4, 0, 4)]
    scores = detector.scorer.score(f, rects, regions)
    heuristic = make_scorer(PerceptionParams(scorer="heuristic")).score(f, rects, regions)
    best_two = set(np.argsort(-heuristic[:5], kind="stable")[:2].tolist())
    for i in range(5):
        assert (0.0 <= scores[i] <= 1.0) if i in best_two else (scores[i] < 0.0)
    np.testing.assert_allclose(scores[5:], heuristic[5:])
