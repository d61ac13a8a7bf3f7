"""What a session recording holds: each controller event as Rerun entities.

The entity paths (``ENTITY``) are the recording's interface: `cell replay` shows them, the tests
read them back, docs/recordings.md lists them. Everything is on one time axis, the drivers' clock
(``sim_time`` in simulation, ``wall_time`` on hardware), and from the first attempt on also on the
``attempt`` axis (a session-wide attempt number, from 1; 0 before the first attempt).
Rows that come in the hundreds (states, events, the commanded joints and TCP paths) are gathered
and sent as columns at each attempt's, scene's and session's end. Only what the controller knew goes in:
frames, detections, the commanded joint paths, its states and records; never ground truth.
"""

from __future__ import annotations

import time
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
import rerun as rr
import rerun.blueprint as rrb

from cell.camera_view import pick_bin_roi
from cell.events import (
    ArmMoving,
    AttemptEnded,
    AttemptStarted,
    Calibrated,
    CellEvent,
    CommandTaken,
    Detected,
    FaultRaised,
    Interrupted,
    MetricsUpdated,
    MotionCut,
    SceneEnded,
    SceneStarted,
    SessionEnded,
    StateChanged,
)
from core import CellLayout, FloatArray, RGBDFrame
from core.gripper import HandModel, grasp_frame
from motion.collision import layout_boxes
from motion.kinematics import ArmKinematics
from perception.types import Detection, GraspRect

ENTITY = {
    "cell": "world/cell",  # the layout's boxes: table, bins, obstacles (static)
    "camera": "world/camera",  # the calibrated camera pose and pinhole (static)
    "rgb": "world/camera/rgb",  # every perceived frame's colour image (JPEG)
    "depth_camera": "world/depth_camera",  # the same camera at half resolution, for the depth (static)
    "depth": "world/depth_camera/depth",  # each frame's depth [mm] at half resolution: shows in 3-D
    "regions": "world/camera/regions",  # object regions' outlines
    "grasps": "world/camera/grasps",  # validated grasps, best first (label: rank, score, kind)
    "rejected": "world/camera/rejected",  # rejected candidates (label: the reason)
    "pick_bin": "pick_bin/rgb",  # the frame cropped to the pick bin
    "candidates": "world/candidates",  # the attempt's validated grasps in 3-D (label: rank)
    "grasp": "world/grasp",  # the attempt's chosen grasp as the hand at its opening
    "push": "world/push",  # a push action's line
    "joints": "arm/joints",  # commanded joint positions [rad], one series per joint
    "tcp_path": "world/tcp_path",  # each move's commanded TCP path [m] (label: the move), at its start
    "state": "state",  # state machine transitions: "source -> state (trigger)"
    "events": "events",  # calibration, scenes, commands, signals, faults, the session's end
    "attempts": "attempts",  # one line per judged attempt
    "attempt": "attempt",  # per-attempt series: success (0/1), cycle_s, perception_ms, wait_s
    "metrics": "metrics",  # rolling session metrics, one series each
}
SIM_TIMELINE = "sim_time"
WALL_TIMELINE = "wall_time"
ATTEMPT_TIMELINE = "attempt"
JPEG_QUALITY = 85
OUTLINE_TOLERANCE_PX = 1.0  # regions' outlines are simplified to within this of the pixel contour
MAX_PATH_RATE_HZ = 20.0  # commanded paths are thinned to this many samples per second
DEPTH_STRIDE = 2  # depth is recorded at every 2nd pixel each way: a quarter of the bytes to write
METRICS = (  # the rolling metrics recorded as series (all of them are in the journal's recomputation)
    "success_rate",
    "completion_rate",
    "action_efficiency",
    "picks_per_hour_clock",
    "cycle_s_mean",
    "perception_ms_mean",
    "arm_wait_s_mean",
)
GREEN, RED, AMBER, GREY = (40, 200, 60), (230, 50, 40), (250, 170, 30), (150, 150, 150)


def outline(contour: npt.NDArray[np.int32]) -> npt.NDArray[np.int32]:
    """A region's contour as a closed strip [px], within :data:`OUTLINE_TOLERANCE_PX` of it
    (a pixel contour has a point per pixel of its edge: most say nothing a line would not)."""
    simple = cv2.approxPolyDP(contour.reshape(-1, 1, 2), OUTLINE_TOLERANCE_PX, True).reshape(-1, 2)
    return np.vstack([simple, simple[:1]])


def rect_outlines(rects: list[GraspRect]) -> npt.NDArray[np.float32]:
    """(N, 5, 2) grasp rectangles' closed outlines in the image [px]: the fingers' inner faces
    ``opening`` apart along the closing direction, ``finger_width`` across."""
    if not rects:
        return np.zeros((0, 5, 2), dtype=np.float32)
    c = np.array([r.center for r in rects], dtype=float)
    angle = np.array([r.angle for r in rects])
    d = np.stack([np.cos(angle), np.sin(angle)], axis=1)
    n = np.stack([-d[:, 1], d[:, 0]], axis=1)
    a = d * np.array([r.opening for r in rects])[:, None] / 2.0
    b = n * np.array([r.finger_width for r in rects])[:, None] / 2.0
    return np.stack([c - a - b, c + a - b, c + a + b, c - a + b, c - a - b], axis=1).astype(np.float32)


class RecordingLog:
    """Writes events to one Rerun recording stream (called from one thread only)."""

    def __init__(
        self,
        stream: rr.RecordingStream,
        layout: CellLayout,
        kin: ArmKinematics,
        hand: HandModel,
        sim: bool,
    ) -> None:
        self.stream = stream
        self.layout = layout
        self.kin = kin
        self.hand = hand
        self.timeline = SIM_TIMELINE if sim else WALL_TIMELINE
        self._wall_offset = time.time() - time.monotonic()  # hardware: the drivers' clock is monotonic
        self._t = 0.0
        self._attempts = 0
        self._camera_logged = False
        self._bin_box: tuple[int, int, int, int] | None = None
        self._texts: dict[str, Pending] = defaultdict(Pending)  # entity -> (text, level) rows
        self._joints = Pending()  # (n_joints,) rows
        self._paths = Pending()  # ((N, 3) strip, label, (N,) times [s]) rows
        self._scalars: dict[str, Pending] = defaultdict(Pending)  # entity -> float rows (series)
        self._move_rows: int | None = None  # where the last move's rows start in ``_joints``
        stream.set_time(ATTEMPT_TIMELINE, sequence=0)  # before the first attempt
        self._log_cell()
        stream.log(ENTITY["joints"], rr.SeriesLines(names=list(kin.spec.arm_joints)), static=True)
        stream.send_blueprint(default_layout())

    # -- time ------------------------------------------------------------------------------

    def _at(self, t: float | None) -> None:
        """Log what follows at the drivers' time ``t`` [s] (the last known time when None)."""
        if t is not None:
            self._t = max(self._t, t)
        self._set(self._t if t is None else t)

    def _set(self, t: float) -> None:
        if self.timeline == SIM_TIMELINE:
            self.stream.set_time(SIM_TIMELINE, duration=t)
        else:
            self.stream.set_time(WALL_TIMELINE, timestamp=t + self._wall_offset)

    def _time_column(self, times: FloatArray) -> rr.TimeColumn:
        if self.timeline == SIM_TIMELINE:
            return rr.TimeColumn(SIM_TIMELINE, duration=times)
        return rr.TimeColumn(WALL_TIMELINE, timestamp=times + self._wall_offset)

    # -- events ----------------------------------------------------------------------------

    def write(self, event: CellEvent) -> None:
        match event:
            case StateChanged():
                text = f"{event.source} -> {event.state} ({event.trigger})"
                self._text(ENTITY["state"], event.t, text, rr.TextLogLevel.INFO)
            case Detected():
                self._at(event.frame.timestamp)
                self._frame(event.frame)
                self._detection(event.detection)
            case AttemptStarted():
                self._attempts += 1
                self.stream.set_time(ATTEMPT_TIMELINE, sequence=self._attempts)
                self._at(event.frame.timestamp)
                for entity in ("grasp", "push"):  # the last attempt's action is not this one's
                    self.stream.log(ENTITY[entity], rr.Clear(recursive=False))
                self._candidates(event.detection)
            case ArmMoving():
                self._motion(event)
            case MotionCut():
                self._cut(event)
            case AttemptEnded():
                self._at(None)
                self._attempt(event)
                self.flush()
            case MetricsUpdated():
                self._at(None)
                self._metrics(event.metrics)
            case Calibrated():
                self._event(event.t, f"calibrated from {event.frames} empty-bin frames")
            case CommandTaken():
                self._event(event.t, f"command {event.command} taken in {event.state}")
            case Interrupted():
                self._event(event.t, f"{event.signal} in {event.state}", rr.TextLogLevel.WARN)
            case SceneStarted():
                self._event(event.t, f"scene {event.scene} started")
            case SceneEnded():
                self._event(event.t, f"scene {event.scene} ended {event.how} after {event.attempts} attempts")
                self.flush()
            case FaultRaised():
                self._event(event.t or None, f"fault: {event.type}: {event.error}", rr.TextLogLevel.ERROR)
            case SessionEnded():
                self._event(event.t or None, f"session ended {event.how} after {event.scenes} scenes")
                self.flush()

    def _event(self, t: float | None, text: str, level: rr.TextLogLevel = rr.TextLogLevel.INFO) -> None:
        self._at(t)
        self._text(ENTITY["events"], self._t if t is None else t, text, level)

    def _text(self, entity: str, t: float, text: str, level: rr.TextLogLevel) -> None:
        self._texts[entity].add(t, self._attempts, (text, str(level)))

    def flush(self) -> None:
        """Send the rows gathered since the last flush, as columns: one call per entity, not
        one per row (a session's states and moves come in the hundreds)."""
        for entity, rows in self._texts.items():
            if rows.times:
                text, level = zip(*rows.take_values(), strict=True)
                self._send(entity, rows, rr.TextLog.columns(text=list(text), level=list(level)))
        for entity, rows in self._scalars.items():
            if rows.times:
                self._send(
                    entity, rows, rr.Scalars.columns(scalars=np.array(rows.take_values(), dtype=float))
                )
        if self._joints.times:
            self._send(
                ENTITY["joints"],
                self._joints,
                rr.Scalars.columns(scalars=np.array(self._joints.take_values())),
            )
        if self._paths.times:
            strips, labels, _ = zip(*self._paths.take_values(), strict=True)
            columns = rr.LineStrips3D.columns(
                strips=list(strips), labels=list(labels), colors=[AMBER] * len(strips)
            )
            self._send(ENTITY["tcp_path"], self._paths, columns)

    def _send(self, entity: str, rows: Pending, columns: Any) -> None:
        times, attempts = rows.take_times()
        index = [self._time_column(np.array(times)), rr.TimeColumn(ATTEMPT_TIMELINE, sequence=attempts)]
        self.stream.send_columns(entity, indexes=index, columns=columns)

    # -- what each event shows ---------------------------------------------------------------

    def _log_cell(self) -> None:
        self.stream.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for box in layout_boxes(self.layout):
            self.stream.log(
                f"{ENTITY['cell']}/{box.name}",
                rr.Transform3D(translation=box.T_world_box[:3, 3], mat3x3=box.T_world_box[:3, :3]),
                rr.Boxes3D(
                    half_sizes=[np.asarray(box.size) / 2.0], colors=[GREY], fill_mode="majorwireframe"
                ),
                static=True,
            )

    def _frame(self, frame: RGBDFrame) -> None:
        if not self._camera_logged:  # the camera does not move: its pose and pinholes are static
            self._log_camera(frame)
        self.stream.log(ENTITY["rgb"], rr.EncodedImage(contents=_jpeg(frame.rgb), media_type="image/jpeg"))
        depth = frame.depth[::DEPTH_STRIDE, ::DEPTH_STRIDE]
        depth_mm = np.nan_to_num(depth * 1000.0, nan=0.0).clip(0, 65535).astype(np.uint16)
        self.stream.log(ENTITY["depth"], rr.DepthImage(depth_mm, meter=1000.0))
        if self._bin_box is not None:
            x0, y0, x1, y1 = self._bin_box
            crop = frame.rgb[y0:y1, x0:x1]
            self.stream.log(
                ENTITY["pick_bin"], rr.EncodedImage(contents=_jpeg(crop), media_type="image/jpeg")
            )

    def _log_camera(self, frame: RGBDFrame) -> None:
        k, T = frame.intrinsics, frame.T_world_camera
        pose = rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3])
        s = DEPTH_STRIDE
        for entity, scale, size in (
            (ENTITY["camera"], 1.0, (k.width, k.height)),
            (ENTITY["depth_camera"], 1.0 / s, (len(range(0, k.width, s)), len(range(0, k.height, s)))),
        ):
            pinhole = rr.Pinhole(
                focal_length=[k.fx * scale, k.fy * scale],
                principal_point=[k.cx * scale, k.cy * scale],  # pixel centres: u_s = u / s
                width=size[0],
                height=size[1],
                camera_xyz=rr.ViewCoordinates.RDF,
                image_plane_distance=0.1,
            )
            self.stream.log(entity, pose, pinhole, static=True)
        ys, xs = np.nonzero(pick_bin_roi(self.layout, frame))
        if len(xs):
            self._bin_box = (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1)
        self._camera_logged = True

    def _detection(self, detection: Detection) -> None:
        self.stream.log(
            ENTITY["regions"],
            rr.LineStrips2D(
                [outline(r.contour) for r in detection.regions],
                colors=[AMBER],
                labels=[f"region {r.label}: {r.height * 1000:.0f} mm" for r in detection.regions],
                show_labels=False,  # on hover: a pile's labels would hide the frame
            ),
        )
        grasps = detection.grasps
        self.stream.log(
            ENTITY["grasps"],
            rr.LineStrips2D(
                rect_outlines([g.rect for g in grasps]),
                colors=[GREEN],
                labels=[f"#{i + 1} {g.score:.2f} {g.kind.value}" for i, g in enumerate(grasps)],
            ),
        )
        self.stream.log(
            ENTITY["rejected"],
            rr.LineStrips2D(
                rect_outlines([r.rect for r in detection.rejected]),
                colors=[RED],
                labels=[r.reason.value + (f": {r.detail}" if r.detail else "") for r in detection.rejected],
                show_labels=False,
            ),
        )

    def _candidates(self, detection: Detection) -> None:
        grasps = detection.grasps
        self.stream.log(
            ENTITY["candidates"],
            rr.Points3D(
                [g.position for g in grasps] if grasps else np.zeros((0, 3)),
                labels=[f"#{i + 1}" for i in range(len(grasps))],
                colors=[GREEN],
                radii=0.004,
            ),
        )

    def _attempt(self, event: AttemptEnded) -> None:
        r = event.record
        outcome = "success" if r.success else (r.failure.value if r.failure else "failed")
        action = f"{r.action}, {r.rung}" if r.rung not in ("", r.action) else r.action
        line = f"scene {event.scene} attempt {r.index} ({action}): {outcome}"
        if r.rejected:  # every reason, perception's and the planner's (planner_*), with its count
            line += " [rejected: " + ", ".join(f"{k} {v}" for k, v in sorted(r.rejected.items())) + "]"
        level = rr.TextLogLevel.INFO if r.success else rr.TextLogLevel.WARN
        self._text(ENTITY["attempts"], self._t, line + (f" - {r.detail}" if r.detail else ""), level)
        for name, value in (
            ("success", float(r.success)),
            ("cycle_s", r.cycle_s),
            ("perception_ms", r.perception_ms),
            ("wait_s", r.wait_s),
        ):
            self._scalar(f"{ENTITY['attempt']}/{name}", value)
        if r.grasp is not None:
            g = r.grasp
            T = grasp_frame(np.asarray(g["position_m"]), g["yaw_rad"], g.get("tilt_rad", 0.0))
            boxes = self.hand.boxes(g["opening_m"], sweep=False)
            self.stream.log(
                ENTITY["grasp"],
                rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]),
                rr.Boxes3D(
                    centers=[b.centre for b in boxes],
                    half_sizes=[b.half for b in boxes],
                    colors=[GREEN if r.success else RED],
                    labels=[f"attempt {r.index}: {outcome}", "", ""],
                    fill_mode="majorwireframe",
                ),
            )
        if r.push is not None:
            p = r.push
            self.stream.log(
                ENTITY["push"],
                rr.Arrows3D(
                    origins=[p["start_m"]],
                    vectors=[np.subtract(p["end_m"], p["start_m"])],
                    colors=[GREEN if r.success else RED],
                    labels=[f"push {p['policy']}"],
                ),
            )

    def _motion(self, event: ArmMoving) -> None:
        traj = event.trajectory
        dt = float(traj.times[1] - traj.times[0]) if len(traj.times) > 1 else 1.0
        step = max(1, round(1.0 / (MAX_PATH_RATE_HZ * max(dt, 1e-6))))
        keep = np.unique(np.r_[np.arange(0, len(traj.times), step), len(traj.times) - 1])
        q, times = traj.positions[keep], event.t + traj.times[keep]
        self._move_rows = len(self._joints.times)
        for t, qi in zip(times, q, strict=True):
            self._joints.add(float(t), self._attempts, qi)
        tcp = np.array([self.kin.fk(qi)[:3, 3] for qi in q])
        self._paths.add(event.t, self._attempts, (tcp, event.name, times))

    def _cut(self, event: MotionCut) -> None:
        """The last move ended at ``event.t``: what it was sent to do after that never happened."""
        self._event(event.t, f"move {event.name} ended early: {event.outcome}", rr.TextLogLevel.WARN)
        rows, start = self._joints, self._move_rows
        if start is not None:
            keep = [i for i in range(len(rows.times)) if i < start or rows.times[i] <= event.t]
            rows.times = [rows.times[i] for i in keep]
            rows.attempts = [rows.attempts[i] for i in keep]
            rows.values = [rows.values[i] for i in keep]
        if self._paths.values:
            tcp, name, times = self._paths.values[-1]
            self._paths.values[-1] = (tcp[times <= event.t + 1e-9], name, times[times <= event.t + 1e-9])
        self._move_rows = None

    def _metrics(self, metrics: dict[str, Any]) -> None:
        for key in METRICS:
            value = metrics.get(key)
            if isinstance(value, int | float) and np.isfinite(value):
                self._scalar(f"{ENTITY['metrics']}/{key}", float(value))

    def _scalar(self, entity: str, value: float) -> None:
        """One point of a series at the current time, sent with the others at the next flush."""
        self._scalars[entity].add(self._t, self._attempts, value)


@dataclass
class Pending:
    """Rows of one entity waiting to be sent: their times [s], attempt numbers and values."""

    times: list[float] = field(default_factory=list)
    attempts: list[int] = field(default_factory=list)
    values: list[Any] = field(default_factory=list)

    def add(self, t: float, attempt: int, value: Any) -> None:
        self.times.append(t)
        self.attempts.append(attempt)
        self.values.append(value)

    def take_values(self) -> list[Any]:
        values, self.values = self.values, []
        return values

    def take_times(self) -> tuple[list[float], list[int]]:
        times, attempts = self.times, self.attempts
        self.times, self.attempts = [], []
        return times, attempts


def default_layout() -> rrb.Blueprint:
    """The viewer's first layout: the camera with the detection on it and the cell in 3-D on the
    left; joints, per-attempt series and the state / attempt log on the right."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(
                    name="camera: regions, grasps, rejected",
                    origin=ENTITY["camera"],
                ),
                rrb.Spatial3DView(name="cell", origin="world"),
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(name="commanded joints [rad]", origin=ENTITY["joints"]),
                rrb.TimeSeriesView(name="per attempt", origin=ENTITY["attempt"]),
                rrb.TextLogView(
                    name="states, attempts, events",
                    contents=[f"+ /{ENTITY['state']}", f"+ /{ENTITY['attempts']}", f"+ /{ENTITY['events']}"],
                ),
                rrb.Spatial2DView(name="pick bin", origin=ENTITY["pick_bin"]),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=False,
    )


def _jpeg(rgb: np.ndarray) -> bytes:
    ok, data = cv2.imencode(
        ".jpg", np.ascontiguousarray(rgb[:, :, ::-1]), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY]
    )
    if not ok:
        raise ValueError("JPEG encoding failed")
    return bytes(data)
