"""The controller's own settings (the config's ``controller:`` section)."""

from __future__ import annotations

from pydantic import Field

from drivers.params import StrictParams


class ControllerParams(StrictParams):
    concurrency: bool = Field(True, description="perceive the next frame while the arm places")
    max_consecutive_failures: int = Field(3, ge=1, description="the thesis's stop rule")
    max_attempts_per_scene: int = Field(60, ge=1)
    background_frames: int = Field(3, ge=1)
    grasp_tries: int = Field(20, ge=1, description="ranked grasps planned before an attempt fails")
    camera_frame_s: float = Field(1 / 30, ge=0.0, description="charged per capture (Kinect frame period)")
    removal_margin_m: float = Field(0.01, gt=0.0, description="region gone: this far below its height")
    grip_force_n: float = Field(40.0, gt=0.0)
    arm_radius_m: float = Field(
        0.06, ge=0.0, description="arm links as balls of this radius when testing the camera's view [m]"
    )
    min_region_px_cleared: int = Field(30, ge=1, description="smaller leftovers do not count as objects [px]")
