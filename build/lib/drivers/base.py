"""Hardware interfaces and the plain data types that cross them.

Units are SI and frames follow REP-103 (metres, radians, z up in the world). Camera data uses the
optical frame convention: x right, y down, z forward along the optical axis.

Every driver follows one lifecycle (CONVENTIONS 5): ``__init__`` does no I/O, so sim and real
drivers construct with no device attached; :meth:`Driver.setup` connects under a timeout whose
error names what hung; :meth:`Driver.shutdown` undoes it. Subclasses implement the two hooks
``_connect`` and ``_disconnect`` and the few abstract methods of their kind.
"""

from __future__ import annotations

import asyncio
import enum
import logging
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar, Self

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel

from drivers.errors import DriverError, DriverTimeout

log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics with Brown-Conrady distortion, in pixels.

    Pixel coordinates are continuous with the centre of pixel (u, v) at (u, v); for an ideal
    640x480 camera centred on its axis that puts the principal point at (319.5, 239.5).

    Attributes:
        width, height: Image size [px].
        fx, fy: Focal lengths [px].
        cx, cy: Principal point [px].
        distortion: (k1, k2, p1, p2, k3), OpenCV's order; zeros for an ideal camera.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    @property
    def K(self) -> FloatArray:
        """The 3x3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def is_distorted(self) -> bool:
        return any(c != 0.0 for c in self.distortion)


@dataclass(frozen=True)
class RGBDFrame:
    """One registered colour + depth image.

    Attributes:
        rgb: (H, W, 3) uint8 colour image.
        depth: (H, W) float32 depth along the optical axis [m]; NaN where invalid.
        intrinsics: Intrinsics of both images (depth is registered to colour).
        T_world_camera: (4, 4) pose of the camera's optical frame in the world, as calibrated
            (on hardware the hand-eye result; in sim the nominal pose, which may differ from the
            true one when a calibration error is configured).
        timestamp: Capture time on the driver's clock [s].
        seq: Frame sequence number, starting at 0 for each camera.
    """

    rgb: npt.NDArray[np.uint8]
    depth: npt.NDArray[np.float32]
    intrinsics: CameraIntrinsics
    T_world_camera: FloatArray
    timestamp: float
    seq: int

    def __post_init__(self) -> None:
        h, w = self.intrinsics.height, self.intrinsics.width
        if self.rgb.shape != (h, w, 3) or self.rgb.dtype != np.uint8:
            raise ValueError(f"rgb must be ({h}, {w}, 3) uint8, got {self.rgb.shape} {self.rgb.dtype}")
        if self.depth.shape != (h, w) or self.depth.dtype != np.float32:
            raise ValueError(f"depth must be ({h}, {w}) float32, got {self.depth.shape} {self.depth.dtype}")
        if self.T_world_camera.shape != (4, 4):
            raise ValueError(f"T_world_camera must be 4x4, got {self.T_world_camera.shape}")

    @property
    def valid(self) -> npt.NDArray[np.bool_]:
        """(H, W) mask of pixels with a depth reading."""
        return np.isfinite(self.depth)


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits, each an array of shape (n_joints,).

    Attributes:
        lower, upper: Position limits [rad] or [m] for prismatic joints.
        velocity: Maximum speed [rad/s].
        acceleration: Maximum acceleration [rad/s^2].
        jerk: Maximum jerk [rad/s^3].
    """

    lower: FloatArray
    upper: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    jerk: FloatArray


@dataclass(frozen=True)
class JointState:
    """Measured joint positions [rad] and velocities [rad/s] at ``timestamp`` [s]."""

    names: tuple[str, ...]
    position: FloatArray
    velocity: FloatArray
    timestamp: float


@dataclass(frozen=True)
class JointTrajectory:
    """A time-parametrised joint path sampled at the control rate.

    Attributes:
        joint_names: The joints the columns refer to.
        times: (N,) sample times from the trajectory start [s], strictly increasing, times[0] == 0.
        positions: (N, n_joints) [rad].
        velocities: (N, n_joints) [rad/s].
    """

    joint_names: tuple[str, ...]
    times: FloatArray
    positions: FloatArray
    velocities: FloatArray

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(self.times[-1])


class ExecutionOutcome(enum.Enum):
    """How a trajectory execution ended."""

    COMPLETED = "completed"
    STOPPED = "stopped"  # a controlled stop was requested (stop() or cancellation)
    PROTECTIVE_STOP = "protective_stop"  # the robot stopped itself (contact, limits, e-stop)


@dataclass(frozen=True)
class ExecutionResult:
    outcome: ExecutionOutcome
    final_state: JointState
    duration_s: float


@dataclass(frozen=True)
class GripResult:
    """What the gripper reports after closing.

    Attributes:
        width: Finger opening when motion ended [m].
        holding: True when the fingers stalled on something before fully closing.
        force: Grip force applied [N] (commanded force where the device does not measure it).
    """

    width: float
    holding: bool
    force: float


@dataclass(frozen=True)
class ArmModel:
    """What the motion layer needs to know about an arm.

    Attributes:
        urdf_path: Path of the URDF the kinematics come from.
        joint_names: Actuated joints in command order.
        tool_frame: Name of the TCP frame in the URDF.
        limits: Joint limits in ``joint_names`` order.
        T_world_base: (4, 4) pose of the robot base in the cell.
        robot: Name of the robot spec the motion layer plans with (ur5, baxter, yumi).
    """

    urdf_path: str
    joint_names: tuple[str, ...]
    tool_frame: str
    limits: JointLimits
    T_world_base: FloatArray = field(default_factory=lambda: np.eye(4))
    robot: str = ""


class Driver(ABC):
    """Shared lifecycle of every driver: construct without I/O, ``setup``, use, ``shutdown``.

    Subclasses set ``kind`` (``world``, ``camera``, ``arm`` or ``gripper``) and implement
    ``_connect`` / ``_disconnect``; the timeout, state checks and logging live here once.
    """

    kind: ClassVar[str]
    Params: ClassVar[type[BaseModel]]
    # Optional vendor libraries (drivers.vendor.VendorModule); the registry refuses a config that
    # names this driver while one is missing, and says which extra installs it.
    vendor_modules: ClassVar[tuple[Any, ...]] = ()

    @classmethod
    def from_params(cls, name: str, params: Any, context: Any) -> Self:
        """Build the driver from its validated ``Params`` and the registry's ``DriverContext``."""
        raise NotImplementedError(f"{cls.__name__} does not define from_params")

    def __init__(self, name: str) -> None:
        self.name = name
        self._ready = False
        # Set by ``cell doctor``: connect and report, but move nothing (e.g. no gripper activation).
        self.probe = False

    @property
    def ready(self) -> bool:
        """True between a successful :meth:`setup` and :meth:`shutdown`."""
        return self._ready

    async def setup(self, timeout_s: float = 10.0) -> None:
        """Connect and check readiness.

        Raises:
            DriverTimeout: The device did not become ready within ``timeout_s`` [s].
            DriverError: The device refused or failed.
        """
        if self._ready:
            return
        try:
            await asyncio.wait_for(self._connect(), timeout_s)
        except TimeoutError as exc:
            raise DriverTimeout(self.name, "setup", timeout_s) from exc
        self._ready = True
        log.info("%s: %s driver ready", self.name, self.kind)

    async def shutdown(self) -> None:
        """Release the device; safe to call more than once."""
        if not self._ready:
            return
        self._ready = False
        await self._disconnect()
        log.info("%s: %s driver shut down", self.name, self.kind)

    async def describe(self) -> dict[str, str]:
        """What ``cell doctor`` shows of a connected device (host, port, firmware, serial...).

        Must not move anything. The default names the driver class only.
        """
        return {"driver": type(self).__name__}

    def _require_ready(self, operation: str) -> None:
        if not self._ready:
            raise DriverError(self.name, f"{operation} called before setup()")

    @abstractmethod
    async def _connect(self) -> None: ...

    @abstractmethod
    async def _disconnect(self) -> None: ...


class Camera(Driver):
    """An RGB-D camera registered to colour."""

    kind: ClassVar[str] = "camera"

    async def capture(self) -> RGBDFrame:
        """Take one frame.

        Raises:
            DriverError: The device failed or is not set up.
        """
        self._require_ready("capture")
        return await self._capture()

    @abstractmethod
    async def _capture(self) -> RGBDFrame: ...


class Arm(Driver):
    """A position-controlled arm that executes joint trajectories."""

    kind: ClassVar[str] = "arm"

    @property
    @abstractmethod
    def model(self) -> ArmModel: ...

    @abstractmethod
    async def joint_state(self) -> JointState: ...

    @abstractmethod
    async def execute(self, trajectory: JointTrajectory) -> ExecutionResult:
        """Run ``trajectory`` to its end; cancelling the task stops the arm (controlled stop)."""

    @abstractmethod
    async def stop(self) -> None:
        """Controlled stop; returns once the arm is still."""

    @property
    @abstractmethod
    def protective_stop(self) -> bool:
        """True while the robot refuses motion after stopping itself."""

    async def recover(self) -> None:
        """Clear a protective stop once it is safe to (an operator's decision), then re-read the
        joints: any trajectory planned before the stop is stale and will be refused.

        Raises:
            DriverError: The device refuses, or this driver cannot recover remotely.
        """
        raise DriverError(self.name, "this arm cannot clear a protective stop remotely; use its pendant")


class Gripper(Driver):
    """A two-finger parallel gripper."""

    kind: ClassVar[str] = "gripper"

    @abstractmethod
    async def open(self, width: float) -> None:
        """Open to ``width`` [m]."""

    @abstractmethod
    async def close(self, force: float) -> GripResult:
        """Close with ``force`` [N] until the fingers stall or meet."""

    @abstractmethod
    async def width(self) -> float:
        """Current opening [m]."""


class World(Driver):
    """A shared environment other drivers of a backend attach to (the simulator)."""

    kind: ClassVar[str] = "world"

    @property
    @abstractmethod
    def now(self) -> float:
        """The world's clock [s]; the controller reads time from it in simulation."""

    @abstractmethod
    def charge(self, seconds: float) -> None:
        """Let ``seconds`` [s] of world time pass with every device holding still.

        In fast simulation physics stands still while the controller computes; charging the
        measured compute time keeps waits, cycle times and picks per hour honest.
        """
