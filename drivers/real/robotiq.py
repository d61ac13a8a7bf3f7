"""Robotiq 2F-85 / 2F-140 gripper through the Robotiq URCap's socket (port 63352).

The URCap on the UR controller serves a line-based ASCII protocol: ``SET <VAR> <value>`` answers
``ack``; ``GET <VAR>`` answers ``<VAR> <value>``. Variables used here (Robotiq 2F-85 manual,
section 4 and the URCap's socket interface): ``ACT`` activation request, ``GTO`` go-to, ``STA``
status (3 = activated), ``POS`` position request / actual (0 open ... 255 closed), ``SPE`` speed
and ``FOR`` force (0-255), ``OBJ`` object detection (0 moving, 1 stopped opening on contact,
2 stopped closing on contact = holding, 3 at the requested position), ``FLT`` fault code.

Position counts map linearly to the opening between ``counts_open`` (fully open,
``max_width_m``) and ``counts_closed`` (fingers touching); calibrate them once per gripper.
Force 0-255 spans the 2F-85's 20-235 N grip force.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from typing import Any, ClassVar

from pydantic import Field

from core import GripResult
from core.errors import DriverError
from core.params import StrictParams
from drivers.base import Gripper
from drivers.registry import DriverContext

log = logging.getLogger(__name__)

OBJ_MOVING, OBJ_OPENING_CONTACT, OBJ_CLOSING_CONTACT, OBJ_AT_POSITION = 0, 1, 2, 3
STA_ACTIVE = 3


class RobotiqParams(StrictParams):
    host: str = Field(description="the UR controller running the Robotiq URCap")
    port: int = Field(63352, ge=1, le=65535)
    max_width_m: float = Field(0.085, gt=0.0, le=0.2, description="opening at counts_open [m]")
    counts_open: int = Field(0, ge=0, le=255)
    counts_closed: int = Field(230, ge=1, le=255, description="position count with the fingers touching")
    force_range_n: tuple[float, float] = Field((20.0, 235.0), description="grip force at FOR 0 and 255 [N]")
    speed: int = Field(255, ge=0, le=255, description="SPE for every motion (0-255)")
    request_timeout_s: float = Field(1.0, gt=0.0)
    motion_timeout_s: float = Field(3.0, gt=0.0, description="longest a full stroke may take [s]")
    activation_timeout_s: float = Field(5.0, gt=0.0)
    poll_s: float = Field(0.02, gt=0.0)


class RobotiqGripper(Gripper):
    """A Robotiq two-finger gripper on the URCap socket."""

    Params: ClassVar[type[StrictParams]] = RobotiqParams

    def __init__(self, name: str, params: RobotiqParams) -> None:
        super().__init__(name)
        self.params = params
        self._reader: asyncio.StreamReader | None = None
        self._writer: asyncio.StreamWriter | None = None
        self._lock = asyncio.Lock()

    @classmethod
    def from_params(cls, name: str, params: Any, context: DriverContext) -> RobotiqGripper:
        return cls(name, params)

    # --- protocol --------------------------------------------------------------------------

    async def _request(self, line: str) -> str:
        if self._writer is None or self._reader is None:
            raise DriverError(self.name, "not connected")
        async with self._lock:
            try:
                self._writer.write(line.encode("ascii") + b"\n")
                await self._writer.drain()
                reply = await asyncio.wait_for(self._reader.readline(), self.params.request_timeout_s)
            except TimeoutError:
                raise DriverError(
                    self.name, f"no reply to {line!r} within {self.params.request_timeout_s} s"
                ) from None
            except (ConnectionError, OSError) as exc:
                raise DriverError(
                    self.name, f"connection to {self.params.host}:{self.params.port} lost: {exc}"
                ) from None
        if not reply:
            raise DriverError(self.name, f"connection to {self.params.host}:{self.params.port} closed")
        return reply.decode("ascii", errors="replace").strip()

    async def set(self, **values: int) -> None:
        """``SET VAR value`` for each pair, in order; each must be acknowledged."""
        for var, value in values.items():
            reply = await self._request(f"SET {var} {int(value)}")
            if reply != "ack":
                raise DriverError(self.name, f"SET {var} {value} answered {reply!r}")

    async def get(self, var: str) -> int:
        reply = await self._request(f"GET {var}")
        parts = reply.split()
        if len(parts) != 2 or parts[0] != var:
            raise DriverError(self.name, f"GET {var} answered {reply!r}")
        return int(parts[1])

    # --- units -----------------------------------------------------------------------------

    def width_of(self, counts: int) -> float:
        """Opening [m] at a position count."""
        p = self.params
        fraction = (counts - p.counts_open) / (p.counts_closed - p.counts_open)
        return float(min(max(1.0 - fraction, 0.0), 1.0) * p.max_width_m)

    def counts_of(self, width: float) -> int:
        p = self.params
        fraction = 1.0 - min(max(width / p.max_width_m, 0.0), 1.0)
        return round(p.counts_open + fraction * (p.counts_closed - p.counts_open))

    def force_counts(self, force_n: float) -> int:
        lo, hi = self.params.force_range_n
        return round(255 * min(max((force_n - lo) / (hi - lo), 0.0), 1.0))

    # --- lifecycle -------------------------------------------------------------------------

    async def _connect(self) -> None:
        p = self.params
        try:
            self._reader, self._writer = await asyncio.open_connection(p.host, p.port)
        except OSError as exc:
            raise DriverError(
                self.name, f"cannot reach the Robotiq URCap at {p.host}:{p.port}: {exc}"
            ) from None
        if await self.get("STA") != STA_ACTIVE:
            if self.probe:
                return  # activation moves the fingers through their stroke: not while probing
            await self.set(ACT=1)
            deadline = time.monotonic() + p.activation_timeout_s
            while await self.get("STA") != STA_ACTIVE:
                if time.monotonic() > deadline:
                    raise DriverError(self.name, f"not activated within {p.activation_timeout_s} s")
                await asyncio.sleep(p.poll_s)
        fault = await self.get("FLT")
        if fault:
            raise DriverError(self.name, f"gripper reports fault {fault} (see the Robotiq manual, FLT)")

    async def _disconnect(self) -> None:
        if self._writer is not None:
            self._writer.close()
            with contextlib.suppress(ConnectionError, OSError):
                await self._writer.wait_closed()
        self._reader = self._writer = None

    async def describe(self) -> dict[str, str]:
        return {
            "host": self.params.host,
            "port": str(self.params.port),
            "status": f"STA {await self.get('STA')}, FLT {await self.get('FLT')}",
            "width_m": f"{await self.width():.4f}",
        }

    # --- motion ----------------------------------------------------------------------------

    async def _move(self, counts: int, force: int) -> int:
        """Go to ``counts``; returns the OBJ status it ended with."""
        self._require_ready("move")
        await self.set(FOR=force, SPE=self.params.speed, POS=counts, GTO=1)
        deadline = time.monotonic() + self.params.motion_timeout_s
        while True:
            status = await self.get("OBJ")
            if status != OBJ_MOVING:
                return status
            if time.monotonic() > deadline:
                raise DriverError(self.name, f"still moving after {self.params.motion_timeout_s} s")
            await asyncio.sleep(self.params.poll_s)

    async def open(self, width: float) -> None:
        await self._move(self.counts_of(width), self.force_counts(self.params.force_range_n[0]))

    async def close(self, force: float) -> GripResult:
        status = await self._move(self.params.counts_closed, self.force_counts(force))
        return GripResult(await self.width(), status == OBJ_CLOSING_CONTACT, force)

    async def width(self) -> float:
        return self.width_of(await self.get("POS"))
