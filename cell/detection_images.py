"""Annotated detection images of every attempt, written as the attempt begins."""

from __future__ import annotations

from pathlib import Path

import cv2

from cell.events import AttemptStarted, CellEvent
from perception.viz import annotate


class DetectionImages:
    """Subscriber: ``<folder>/sceneNNN_attemptNNN.jpg`` for each attempt's frame and detection."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder

    def on_event(self, event: CellEvent) -> None:
        if isinstance(event, AttemptStarted):
            path = self.folder / f"scene{event.scene:03d}_attempt{event.index:03d}.jpg"
            cv2.imwrite(str(path), annotate(event.frame, event.detection, scale=1))
