"""Annotated detection images like the papers' figures.

Regions in green with their height, validated grasps in blue (tilted ones in orange with an
arrow where the palm leans, flush ones in cyan), rejected candidates in red with their reason
codes, the chosen grasp thick in yellow (with its arrow when tilted).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

import cv2
import numpy as np
import numpy.typing as npt

from core import RGBDFrame
from perception.geometry import project
from perception.types import Detection, GraspKind, GraspPose, GraspRect

GREEN, BLUE, RED, YELLOW, WHITE = (60, 200, 60), (255, 140, 0), (40, 40, 230), (0, 230, 255), (255, 255, 255)
ORANGE, CYAN = (0, 140, 255), (230, 230, 0)
KIND_COLOUR = {GraspKind.NORMAL: BLUE, GraspKind.TILTED: ORANGE, GraspKind.FLUSH: CYAN}
LEAN_ARROW_M = 0.04  # the arrow of a tilted grasp: where its palm centre is, this far up the approach [m]
SHORT = {
    "nan_depth": "NaN",
    "collision": "COL",
    "too_wide": "WIDE",
    "too_narrow": "NARROW",
    "out_of_image": "OUT",
    "no_depth_at_object": "NOD",
    "avoided": "AVD",
    "bin_wall": "WALL",
    "hand_collision": "HAND",
    "off_object": "OFF",
    "planner": "PLAN",
}


def _draw_rect(
    img: npt.NDArray[np.uint8], rect: GraspRect, colour: tuple[int, int, int], thickness: int
) -> None:
    c = np.asarray(rect.center)
    d = rect.direction
    p = np.array([-d[1], d[0]]) * rect.finger_width / 2
    a, b = rect.finger_centres()
    for face in (a, b):
        pts = np.array([face + p, face - p], dtype=np.int32)
        cv2.line(img, tuple(pts[0]), tuple(pts[1]), colour, thickness + 1, cv2.LINE_AA)
    cv2.line(img, tuple(a.astype(int)), tuple(b.astype(int)), colour, thickness, cv2.LINE_AA)
    cv2.circle(img, tuple(c.astype(int)), thickness + 1, colour, -1, cv2.LINE_AA)


def _draw_lean(
    img: npt.NDArray[np.uint8], frame: RGBDFrame, pose: GraspPose, colour: tuple[int, int, int], scale: int
) -> None:
    """An arrow from a tilted grasp's TCP to the point ``LEAN_ARROW_M`` back up its approach."""
    T = pose.tcp_pose()
    ends = np.stack([T[:3, 3], T[:3, 3] - LEAN_ARROW_M * T[:3, 2]])
    T_cw = np.linalg.inv(frame.T_world_camera)
    uv = project(ends @ T_cw[:3, :3].T + T_cw[:3, 3], frame.intrinsics) * scale
    a, b = (tuple(int(x) for x in np.rint(p)) for p in uv)
    cv2.arrowedLine(img, a, b, colour, 2, cv2.LINE_AA, tipLength=0.3)


def annotate(frame: RGBDFrame, detection: Detection, scale: int = 2) -> npt.NDArray[np.uint8]:
    """BGR image of ``frame`` with the detection drawn on it, upscaled ``scale`` times."""
    bgr = np.ascontiguousarray(frame.rgb[:, :, ::-1])
    resized = cv2.resize(bgr, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    img: npt.NDArray[np.uint8] = np.asarray(resized, dtype=np.uint8)

    def scaled(rect: GraspRect) -> GraspRect:
        return GraspRect(
            (rect.center[0] * scale, rect.center[1] * scale),
            rect.angle,
            rect.opening * scale,
            rect.finger_width * scale,
            rect.source,
            rect.region,
            rect.score,
        )

    for region in detection.regions:
        cv2.polylines(img, [region.contour.reshape(-1, 1, 2) * scale], True, GREEN, 1, cv2.LINE_AA)
        u, v = (int(x * scale) for x in region.centroid)
        cv2.putText(
            img,
            f"{1000 * region.height:.0f}mm",
            (u + 4, v - 4),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.4,
            GREEN,
            1,
            cv2.LINE_AA,
        )
    for rej in detection.rejected:
        _draw_rect(img, scaled(rej.rect), RED, 1)
    for pose in detection.grasps[1:]:
        _draw_rect(img, scaled(pose.rect), KIND_COLOUR[pose.kind], 1)
        if pose.kind != GraspKind.NORMAL:
            _draw_lean(img, frame, pose, KIND_COLOUR[pose.kind], scale)
    if detection.grasps:
        best = detection.grasps[0]
        _draw_rect(img, scaled(best.rect), YELLOW, 3)
        if best.kind != GraspKind.NORMAL:
            _draw_lean(img, frame, best, YELLOW, scale)
    counts = Counter(SHORT[r.reason.value] for r in detection.rejected)
    kinds = Counter(g.kind.value for g in detection.grasps)
    lines = [
        f"{len(detection.regions)} regions, {len(detection.grasps)} valid grasps (blue, best yellow)",
        "kinds: " + ", ".join(f"{k} {n}" for k, n in sorted(kinds.items())) + " (tilted orange, flush cyan)",
        "rejected (red): " + (", ".join(f"{k} {n}" for k, n in sorted(counts.items())) or "none"),
    ]
    if detection.reason:
        lines.append(f"no grasp: {detection.reason}")
    total = sum(detection.timings_ms.values())
    lines.append(f"perception {total:.1f} ms")
    for i, text in enumerate(lines):
        y = 22 + 20 * i
        cv2.putText(img, text, (10, y), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(img, text, (10, y), cv2.FONT_HERSHEY_SIMPLEX, 0.55, WHITE, 1, cv2.LINE_AA)
    return img


def side_by_side(images: Sequence[npt.NDArray[np.uint8]], titles: Sequence[str]) -> npt.NDArray[np.uint8]:
    """BGR ``images`` in a row, each under its title, padded to the tallest."""
    height = max(im.shape[0] for im in images)
    panels = []
    for im, title in zip(images, titles, strict=True):
        panel = np.zeros((height + 40, im.shape[1] + 10, 3), np.uint8)
        panel[40 : 40 + im.shape[0], 5 : 5 + im.shape[1]] = im
        cv2.putText(panel, title, (8, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (255, 255, 255), 2, cv2.LINE_AA)
        panels.append(panel)
    out: npt.NDArray[np.uint8] = np.hstack(panels)
    return out
