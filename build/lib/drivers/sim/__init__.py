"""PyBullet backends of the driver interfaces, and the sim world they share."""

from drivers.sim.camera import SimKinectCamera, SimKinectParams, intrinsics_from_fov
from drivers.sim.ground_truth import GroundTruth, ObjectTruth
from drivers.sim.noise import KinectNoiseParams, apply_kinect_noise
from drivers.sim.objects import OBJECT_CLASSES, ObjectSpec
from drivers.sim.scene import SceneRecord, generate_scene
from drivers.sim.world import SimWorld, SimWorldParams

__all__ = [
    "OBJECT_CLASSES",
    "GroundTruth",
    "KinectNoiseParams",
    "ObjectSpec",
    "ObjectTruth",
    "SceneRecord",
    "SimKinectCamera",
    "SimKinectParams",
    "SimWorld",
    "SimWorldParams",
    "apply_kinect_noise",
    "generate_scene",
    "intrinsics_from_fov",
]
