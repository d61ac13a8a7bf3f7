"""``cell dataset`` keeps the frames and tried rectangles the detectors learn from, and
``cell evaluate`` scores a detector on its test scenes, made again from their seeds in sim."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cell.cli import main
from perception.rect_data import load_background, load_scenes
from perception.rotated import matches


def test_a_dataset_keeps_its_frames_and_evaluate_scores_on_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = tmp_path / "data"
    args = ["dataset", "--out", str(data), "--train", "1", "--val", "1", "--test", "2", "--per-scene", "4"]
    assert main(args) == 0
    capsys.readouterr()
    test = load_scenes(data / "test_frames.npz")
    assert len(test.frames) == 2 and len(load_background(data / "background.npz")) == 3
    with np.load(data / "test.npz") as patches:
        assert len(test.rects) == len(patches["labels"])  # one rectangle per tried patch
        assert test.held.tolist() == patches["labels"].astype(bool).tolist()
    u0, v0, u1, v1 = test.bin_box
    assert 0 <= u0 < u1 <= 640 and 0 <= v0 < v1 <= 480
    inside = (
        (test.rects[:, 0] >= u0)
        & (test.rects[:, 0] < u1)
        & (test.rects[:, 1] >= v0)
        & (test.rects[:, 1] < v1)
    )
    assert inside.all()  # every tried grasp lies in the pick bin's box
    # A held rectangle meets the metric against itself: the ground truth is well formed.
    held = test.rects[test.held]
    assert len(held) and matches(held, held).all()

    assert main(["evaluate", "--data", str(data), "--detector", "analytic", "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    row = result["detectors"]["analytic"]
    assert result["test_scenes"] == 2 and set(result["detectors"]) == {"analytic"}
    for key in ("rectangle_metric", "grasp_trial"):
        assert row[key]["scenes"] == 2 and 0 <= row[key]["hits"] <= 2 - row["no_grasp_scenes"]
    # The analytic pipeline's top grasp is one of its own tried candidates whenever it was tried.
    assert row["rectangle_metric"]["hits"] >= 1

    assert main(["evaluate", "--data", str(tmp_path / "none")]) == 2
    assert "cell dataset" in capsys.readouterr().err
