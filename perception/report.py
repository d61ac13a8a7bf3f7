"""Detections as plain JSON-ready data (for det.json, journals and the Zenoh bus)."""

from __future__ import annotations

from typing import Any

from perception.types import Detection, GraspPose, GraspRect


def rect_json(rect: GraspRect) -> dict[str, Any]:
    return {
        "center_px": [round(rect.center[0], 2), round(rect.center[1], 2)],
        "angle_rad": round(rect.angle, 4),
        "opening_px": round(rect.opening, 2),
        "finger_width_px": round(rect.finger_width, 2),
        "source": rect.source,
        "region": rect.region,
        "score": round(rect.score, 4),
    }


def grasp_json(pose: GraspPose) -> dict[str, Any]:
    return {
        "position_m": [round(float(v), 5) for v in pose.position],
        "yaw_rad": round(pose.yaw, 4),
        "tilt_rad": round(pose.tilt, 4),
        "kind": pose.kind.value,
        "opening_m": round(pose.opening, 5),
        "approach_depth_m": round(pose.approach_depth, 5),
        "object_height_m": round(pose.object_height, 5),
        "score": round(pose.score, 4),
        "rect": rect_json(pose.rect),
    }


def detection_json(detection: Detection) -> dict[str, Any]:
    return {
        "grasps": [grasp_json(g) for g in detection.grasps],
        "rejected": [
            {"reason": r.reason.value, "detail": r.detail, "rect": rect_json(r.rect)}
            for r in detection.rejected
        ],
        "regions": [
            {
                "label": r.label,
                "area_px": r.area,
                "centroid_px": list(r.centroid),
                "height_m": round(r.height, 4),
            }
            for r in detection.regions
        ],
        "reason": detection.reason,
        "timings_ms": {k: round(v, 3) for k, v in detection.timings_ms.items()},
    }
