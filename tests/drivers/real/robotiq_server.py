"""A loopback server speaking the Robotiq URCap socket protocol (port 63352), with a simulated
2F-85 behind it: activation takes a while, fingers move at a finite speed, an object of a given
width stops them (OBJ 2), and the connection can be dropped on cue.

Protocol as the URCap serves it: ``SET VAR value [VAR value ...]`` -> ``ack``;
``GET VAR`` -> ``VAR value``; unknown variables -> ``?``.
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass, field


@dataclass
class Fake2F85:
    counts_closed: int = 230  # fingers touch here
    object_counts: int | None = None  # an object stops the fingers at this count when closing
    activation_s: float = 0.05
    counts_per_s: float = 2000.0
    act: int = 0
    sta: int = 0
    gto: int = 0
    pos_request: int = 0
    position: float = 0.0
    speed: int = 255
    force: int = 0
    fault: int = 0
    activated_at: float | None = None
    moving_since: float | None = None
    drop_after_requests: int | None = None
    requests: int = 0
    log: list[str] = field(default_factory=list)

    def update(self) -> None:
        now = time.monotonic()
        if self.act and self.activated_at is not None and now - self.activated_at >= self.activation_s:
            self.sta = 3
        if self.sta == 3 and self.gto and self.moving_since is not None:
            step = self.counts_per_s * (now - self.moving_since)
            self.moving_since = now
            target = float(min(self.pos_request, self.counts_closed))
            if self.object_counts is not None and self.pos_request > self.object_counts:
                target = min(target, float(self.object_counts))
            if self.position < target:
                self.position = min(target, self.position + step)
            else:
                self.position = max(target, self.position - step)

    def obj(self) -> int:
        self.update()
        if self.sta != 3 or not self.gto:
            return 0
        target = min(self.pos_request, self.counts_closed)
        if self.object_counts is not None and self.pos_request > self.object_counts:
            return 2 if abs(self.position - self.object_counts) < 0.5 else 0
        return 3 if abs(self.position - target) < 0.5 else 0

    def handle(self, line: str) -> str:
        parts = line.split()
        if not parts:
            return "?"
        if parts[0] == "SET" and len(parts) >= 3 and len(parts) % 2 == 1:
            for var, value in zip(parts[1::2], parts[2::2], strict=True):
                v = int(value)
                self.log.append(f"{var}={v}")
                if var == "ACT":
                    self.act, self.activated_at = v, time.monotonic() if v else None
                elif var == "GTO":
                    self.gto, self.moving_since = v, time.monotonic()
                elif var == "POS":
                    self.pos_request = v
                elif var == "SPE":
                    self.speed = v
                elif var == "FOR":
                    self.force = v
                else:
                    return "?"
            return "ack"
        if parts[0] == "GET" and len(parts) == 2:
            self.update()
            value = {
                "STA": self.sta,
                "ACT": self.act,
                "GTO": self.gto,
                "POS": round(self.position),
                "PRE": self.pos_request,
                "OBJ": self.obj(),
                "FLT": self.fault,
                "SPE": self.speed,
                "FOR": self.force,
            }.get(parts[1])
            return "?" if value is None else f"{parts[1]} {value}"
        return "?"


class RobotiqServer:
    """``async with RobotiqServer(gripper) as port:`` serves on 127.0.0.1:port."""

    def __init__(self, gripper: Fake2F85) -> None:
        self.gripper = gripper
        self._server: asyncio.AbstractServer | None = None

    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        g = self.gripper
        try:
            while line := await reader.readline():
                g.requests += 1
                if g.drop_after_requests is not None and g.requests > g.drop_after_requests:
                    break  # the URCap (or the network) went away
                writer.write((g.handle(line.decode().strip()) + "\n").encode())
                await writer.drain()
        finally:
            writer.close()

    async def __aenter__(self) -> int:
        self._server = await asyncio.start_server(self._client, "127.0.0.1", 0)
        return int(self._server.sockets[0].getsockname()[1])

    async def __aexit__(self, *exc: object) -> None:
        assert self._server is not None
        self._server.close()
        await self._server.wait_closed()
