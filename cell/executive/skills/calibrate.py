"""``calibrating``: the arm to observe, the empty bin's background from a few frames."""

from __future__ import annotations

import asyncio

from cell.camera_view import CameraView, pick_bin_roi
from cell.events import Calibrated
from cell.executive.context import SkillContext
from cell.executive.rig import Calibration
from cell.executive.skill import Skill
from cell.executive.table import Outcome
from core import RGBDFrame
from perception.background import make_background
from perception.pipeline import GraspDetector


class Calibrate(Skill):
    """Arm to observe, the background from empty-bin frames, the bin's image area and view."""

    name = "calibrate"

    async def run(self, ctx: SkillContext) -> Outcome:
        rig = ctx.rig
        await rig.move_to_observe()
        frames: list[RGBDFrame] = []
        while len(frames) < rig.params.background_frames:  # unusable frames are skipped (a fault
            frame, problem = await rig.capture()  # after health.max_bad_frames in a row)
            if problem is None:
                frames.append(frame)
            await asyncio.sleep(0)  # commands (an e-stop) are served between frames
        roi = pick_bin_roi(rig.layout, frames[0]) if rig.roi is None else rig.roi

        def build() -> Calibration:
            background = make_background(frames, rig.perception.background)
            detector = GraspDetector(rig.perception, background, rig.hand, rig.layout.pick_bin)
            detector.roi = roi
            return Calibration(background, detector, CameraView.of(rig.layout, frames[0], roi))

        # On a worker thread (a background model and a detector, a scorer's weights loaded: tenths
        # of a second), so the event loop serves an e-stop meanwhile.
        rig.calibration = await asyncio.to_thread(build)
        rig.events.emit(Calibrated(len(frames), rig.now()))
        return Outcome.CALIBRATED
