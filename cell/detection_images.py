"""Annotated detection images of every attempt, written as the attempt begins."""

from __future__ import annotations

from pathlib import Path

import cv2

from cell.events import AttemptStarted, CellEvent
from perception.viz import annotate


def attempt_image(folder: Path, scene: int, index: int) -> Path:
    """Where the annotated image of attempt ``index`` of ``scene`` is, in a session's detections."""
    return folder / f"scene{scene:03d}_attempt{index:03d}.jpg"


class DetectionImages:
    """Subscriber: ``<folder>/sceneNNN_attemptNNN.jpg`` for each attempt's frame and detection."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder

    def on_event(self, event: CellEvent) -> None:
        if isinstance(event, AttemptStarted):
            path = attempt_image(self.folder, event.scene, event.index)
            cv2.imwrite(str(path), annotate(event.frame, event.detection, scale=1))
