"""Hardware interfaces: the driver lifecycle and one small base class per device kind.

The plain data types that cross these interfaces (frames, joint states, trajectories, grip
results) live in the leaf package :mod:`core`; units are SI and frames follow REP-103.

Every driver follows one lifecycle (CONVENTIONS 5): ``__init__`` does no I/O, so sim and real
drivers construct with no device attached; :meth:`Driver.setup` connects under a timeout whose
error names what hung; :meth:`Driver.shutdown` undoes it. Subclasses implement the two hooks
``_connect`` and ``_disconnect`` and the few abstract methods of their kind.
"""

from __future__ import annotations

import asyncio
import logging
from abc import ABC, abstractmethod
from typing import Any, ClassVar, Protocol, Self, runtime_checkable

from pydantic import BaseModel

from core import (
    ArmModel,
    CameraIntrinsics,
    DriverError,
    DriverTimeout,
    ExecutionResult,
    FloatArray,
    GripResult,
    JointState,
    JointTrajectory,
    RGBDFrame,
)
from core.gripper import GripperSpec

log = logging.getLogger(__name__)


@runtime_checkable
class DeclaresPose(Protocol):
    """Camera parameters that fix where the camera looks before it connects (a hand-eye result,
    a sim camera's pose): ``cell check`` tests that it sees the whole pick bin."""

    def T_world_camera(self) -> FloatArray: ...


@runtime_checkable
class DeclaresIntrinsics(Protocol):
    """Camera parameters that fix the image before it connects (a sim camera's size and FOV)."""

    def declared_intrinsics(self) -> CameraIntrinsics: ...


@runtime_checkable
class FitsGripper(Protocol):
    """World parameters that size what they create to the arm's gripper (a sim world's objects):
    loading a config fills in what they leave out from the robot its arm names."""

    def for_gripper(self, gripper: GripperSpec) -> BaseModel: ...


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
