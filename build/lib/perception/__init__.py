"""Pure functions on frames: background, regions, grasp candidates, validation, scoring, geometry.

No simulator imports: everything here runs unchanged on real camera data.
"""

from perception.background import BackgroundParams, DepthBackground, RgbGmmBackground, make_background
from perception.candidates import GENERATORS, CandidateParams
from perception.geometry import deproject, distort_normalized, grasp_poses, project, undistort_normalized
from perception.gripper import GripperGeometry
from perception.pipeline import GraspDetector, PerceptionParams
from perception.scoring import GraspScorer, HeuristicScorer, RandomScorer
from perception.types import Detection, GraspPose, GraspRect, Region, Reject, Rejected

__all__ = [
    "GENERATORS",
    "BackgroundParams",
    "CandidateParams",
    "DepthBackground",
    "Detection",
    "GraspDetector",
    "GraspPose",
    "GraspRect",
    "GraspScorer",
    "GripperGeometry",
    "HeuristicScorer",
    "PerceptionParams",
    "RandomScorer",
    "Region",
    "Reject",
    "Rejected",
    "RgbGmmBackground",
    "deproject",
    "distort_normalized",
    "grasp_poses",
    "make_background",
    "project",
    "undistort_normalized",
]
