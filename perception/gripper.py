"""The parallel gripper as perception sees it: stroke and finger sizes, in metres."""

from __future__ import annotations

from pydantic import Field

from core.params import StrictParams


class GripperGeometry(StrictParams):
    max_opening_m: float = Field(0.085, gt=0.0, le=0.5, description="widest opening [m]")
    min_opening_m: float = Field(0.0, ge=0.0, description="opening with the fingers closed [m]")
    finger_width_m: float = Field(0.022, gt=0.0, description="across the closing direction [m]")
    finger_thickness_m: float = Field(0.010, gt=0.0, description="along the closing direction [m]")
    finger_depth_m: float = Field(0.035, gt=0.0, description="deepest the fingertips reach below a top [m]")
    contact_margin_m: float = Field(
        0.006, ge=0.0, description="gap left between each finger and the object when trimming [m]"
    )
    clearance_m: float = Field(0.01, ge=0.0, description="surface under a finger below the grasp [m]")
    tcp_to_tip_m: float = Field(0.01, ge=0.0, description="the TCP sits this far above the fingertips [m]")
