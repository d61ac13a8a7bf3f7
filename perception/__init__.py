"""Pure functions on frames: geometry now; background, regions, candidates, validation follow."""

from perception.geometry import deproject, distort_normalized, project, undistort_normalized

__all__ = ["deproject", "distort_normalized", "project", "undistort_normalized"]
