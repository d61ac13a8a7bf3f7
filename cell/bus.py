"""The cell's Zenoh bus: state, events, metrics and detections out; commands and status in.

Key space under ``<prefix>`` (default ``pickcell/<cell_id>``), JSON payloads with a ``schema``
version and timestamps (docs/zenoh.md):

- ``state`` on every transition, ``event`` per attempt and fault, ``metrics`` at least once a
  second while running, ``detections`` (ranked grasps of the last frame);
- queryables ``cmd/{start,pause,resume,stop,estop}`` replying ``{accepted, reason, state}``, and
  ``status`` replying the current state and metrics;
- liveliness tokens ``alive`` (monitors watch it) and ``owner/<session id>`` (the prefix's claim).

A cell is a peer that listens (the default: one cell, monitors connect to it) or, in a fleet, a
client of a Zenoh router that listens on nothing (``mode: client``, ``connect: [ROUTER]``;
docs/scale.md). Either way it refuses to open when another live cell already holds its key
prefix: commands must reach exactly the cell addressed.

Zenoh's Python API is synchronous with callbacks on Zenoh's threads: callbacks only hand queries
to the event loop with ``call_soon_threadsafe``; replies and puts happen on the loop's thread.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import re
import time
from collections.abc import Awaitable, Callable, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import zenoh
from pydantic import AfterValidator, Field, model_validator

from cell.executive.commands import command_names
from cell.journal import json_default
from core.errors import ConfigError, DriverError
from core.params import StrictParams

log = logging.getLogger(__name__)

SCHEMA = 1
PREFIX_CHECK_S = 2.0  # the liveliness query's bound; routers and peers answer in about 1 ms


# A Zenoh locator: protocol/host:port (IPv6 in brackets), or a Unix socket path; metadata after ?.
ENDPOINT = re.compile(
    r"^(?:(?:tcp|udp|tls|quic|ws)/(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.\-]*):(?:\d{1,5})"
    r"|unixsock-stream/\S+)(?:[?#]\S*)?$"
)
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "[::1]")


def parse_endpoint(value: str) -> str:
    """``value`` if it is a Zenoh endpoint.

    Raises:
        ValueError: It is not (the message shows one that is).
    """
    if not ENDPOINT.match(value) or (":" in value and _port(value) > 65535):
        raise ValueError(f"{value!r} is not a Zenoh endpoint (e.g. tcp/127.0.0.1:7447)")
    return value


def _port(endpoint: str) -> int:
    tail = endpoint.split("?", 1)[0].split("#", 1)[0].rsplit(":", 1)[-1]
    return int(tail) if tail.isdigit() else 0


Endpoint = Annotated[str, AfterValidator(parse_endpoint)]


PEER_LISTEN: tuple[str, ...] = ("tcp/127.0.0.1:7447",)


class BusParams(StrictParams):
    enabled: bool = True
    mode: Literal["peer", "client"] = Field("peer", description="client: a fleet member of a router")
    listen: tuple[Endpoint, ...] = Field(PEER_LISTEN, description="a peer's endpoints; a client's are none")
    connect: tuple[Endpoint, ...] = Field((), description="a client's router(s); a peer's other peers")
    prefix: str | None = Field(None, description="key prefix; default pickcell/<cell_id>")
    metrics_period_s: float = Field(1.0, gt=0.0, le=60.0)
    camera_rate_hz: float = Field(0.0, ge=0.0, le=30.0, description="camera/rgb JPEG rate; 0 = off")
    lease_ms: int = Field(
        10000, ge=100, le=600000, description="a lost session is declared gone after this [ms] (Zenoh lease)"
    )
    subscriber_wait_s: float = Field(
        0.5, ge=0.0, le=10.0, description="at open, wait this long for connected monitors to subscribe [s]"
    )
    zenoh_config: str | None = Field(
        None, description="a Zenoh JSON5 config file applied first (authentication, TLS, access control)"
    )

    @property
    def reach(self) -> tuple[str, tuple[str, ...]]:
        """The key and endpoints that say where the bus is: a peer's ``listen``, a client's
        ``connect``."""
        return ("bus.listen", self.listen) if self.mode == "peer" else ("bus.connect", self.connect)

    @model_validator(mode="before")
    @classmethod
    def _a_client_listens_on_nothing(cls, data: Any) -> Any:
        """A client connects to its router and listens on nothing: no port to collide on."""
        if not isinstance(data, dict) or data.get("mode") != "client":
            return data
        if data.get("listen"):
            raise ValueError("a client listens on nothing: drop bus.listen, or use mode peer")
        if not data.get("connect"):
            raise ValueError("a client needs bus.connect: its router's endpoint, e.g. tcp/127.0.0.1:7447")
        return {**data, "listen": ()}


def fleet_member(params: BusParams, connect: tuple[str, ...]) -> BusParams:
    """``params`` as a client of the router(s) at ``connect`` (``cell run --connect``)."""
    fields = params.model_dump(exclude={"listen", "connect", "mode", "enabled"})
    return BusParams(**fields, enabled=True, mode="client", connect=connect)


def exposure_warning(params: BusParams, base_dir: Path | None = None) -> str | None:
    """A warning when the bus listens beyond loopback with nobody to authenticate commands."""
    if not params.enabled:
        return None
    key, endpoints = params.reach
    exposed = [e for e in endpoints if e.startswith(("tcp/", "udp/", "tls/", "quic/", "ws/"))]
    exposed = [e for e in exposed if not any(f"/{h}:" in e for h in LOOPBACK_HOSTS)]
    if not exposed:
        return None
    if params.zenoh_config:
        with contextlib.suppress(ConfigError):
            user = zenoh_config(params, base_dir).get_json("transport/auth/usrpwd/user")
            if user not in ("null", '""'):
                return None
    return (
        f"{key} {exposed} is reachable beyond this machine and nothing authenticates commands: "
        "anyone on the network can stop or start the cell (bus.zenoh_config: docs/zenoh.md, Security)"
    )


def zenoh_config(params: BusParams, base_dir: Path | None = None) -> zenoh.Config:
    """A Zenoh config from the bus section: the optional file, then mode and endpoints.

    Raises:
        ConfigError: The Zenoh config file is missing or invalid.
    """
    if params.zenoh_config:
        path = Path(params.zenoh_config)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        if not path.is_file():
            raise ConfigError(path, "bus.zenoh_config", "file not found")
        try:
            config = zenoh.Config.from_file(str(path))
        except Exception as exc:  # zenoh raises its own error type with the parser's message
            raise ConfigError(path, "bus.zenoh_config", f"invalid Zenoh config: {exc}") from None
    else:
        config = zenoh.Config()
    with_endpoints(config, params.mode, params.listen, params.connect)
    config.insert_json5("transport/link/tx/lease", str(params.lease_ms))
    return config


def with_endpoints(
    config: zenoh.Config, mode: str, listen: Sequence[str], connect: Sequence[str] | None
) -> zenoh.Config:
    """``config`` as every pickcell session opens: ``mode``, multicast scouting off (each names
    whom it connects to), its listen endpoints and, unless None (the file's stand), its connect
    endpoints."""
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if connect is not None:
        config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    return config


def message(kind: str, **fields: Any) -> str:
    return json.dumps(
        {"schema": SCHEMA, "kind": kind, "wall_time": time.time(), **fields}, default=json_default
    )


CommandHandler = Callable[[str], Awaitable[tuple[bool, str]]]


def payload_problem(payload: bytes) -> str:
    """Why a command's payload is refused ("" if it is none, or a JSON object)."""
    if not payload:
        return ""
    try:
        body = json.loads(payload)
    except (UnicodeDecodeError, json.JSONDecodeError):
        return "payload is not JSON"
    return "" if isinstance(body, dict) else "payload must be a JSON object"


class CellBus:
    """One Zenoh session for one controller."""

    def __init__(self, cell_id: str, params: BusParams, base_dir: Path | None = None) -> None:
        self.cell_id = cell_id
        self.params = params
        self.prefix = params.prefix or f"pickcell/{cell_id}"
        self._config = zenoh_config(params, base_dir)
        self._session: Any = None
        self._publishers: dict[str, Any] = {}
        self._declared: list[Any] = []
        self._loop: asyncio.AbstractEventLoop | None = None
        self._queries: asyncio.Queue[tuple[str, Any]] | None = None
        self._worker: asyncio.Task[None] | None = None
        self.on_command: CommandHandler | None = None
        self.lost = False  # the session failed under the cell (publishing stopped)
        self.state_of: Callable[[], str] = lambda: "unknown"
        self.metrics_of: Callable[[], dict[str, Any]] = dict

    async def open(self) -> None:
        """Open the session, declare publishers, queryables and the liveliness token.

        Raises:
            DriverError: Zenoh could not open (e.g. the listen port is taken).
        """
        self._loop = asyncio.get_running_loop()
        self._queries = asyncio.Queue()
        try:
            self._session = zenoh.open(self._config)
        except Exception as exc:
            raise DriverError(
                "bus", f"Zenoh session did not open on {list(self.params.reach[1])}: {exc}"
            ) from None
        # Claim the prefix first, then look for other claims: of two cells started at once with
        # one id, the later to look sees the other (both may refuse; neither runs beside the other).
        claim = f"{self.prefix}/owner/{self._session.zid()}"
        owner = self._session.liveliness().declare_token(claim)
        if await asyncio.to_thread(self._other_owners, claim):
            owner.undeclare()
            self._session.close()
            self._session = None
            raise DriverError(
                "bus",
                f"another live cell already holds {self.prefix} on this bus (give each cell its own "
                "cell_id; a crashed one's token lasts bus.lease_ms)",
            )
        self._declared.append(owner)
        for key in ("state", "event", "metrics", "detections", "camera/rgb"):
            self._publishers[key] = self._session.declare_publisher(f"{self.prefix}/{key}")
        for name in command_names():
            self._declared.append(
                self._session.declare_queryable(f"{self.prefix}/cmd/{name}", self._handoff(name))
            )
        self._declared.append(
            self._session.declare_queryable(f"{self.prefix}/status", self._handoff("status"))
        )
        self._declared.append(self._session.liveliness().declare_token(f"{self.prefix}/alive"))
        self._worker = asyncio.create_task(self._serve())
        # Monitors already connected get every state from the first one: wait (briefly) until
        # Zenoh routes the state key to a subscriber.
        deadline = time.monotonic() + self.params.subscriber_wait_s
        while time.monotonic() < deadline and not self._publishers["state"].matching_status.matching:
            await asyncio.sleep(0.02)
        log.info("%s: bus open under %s", self.cell_id, self.prefix)

    def _other_owners(self, own: str) -> list[str]:
        """Other live sessions than ``own``'s claim that claim this prefix (cells with the same id)."""
        replies = self._session.liveliness().get(f"{self.prefix}/owner/*", timeout=PREFIX_CHECK_S)
        keys = [str(reply.ok.key_expr) for reply in replies if reply.ok is not None]
        return [key for key in keys if key != own]

    def _handoff(self, name: str) -> Callable[[Any], None]:
        loop, queue = self._loop, self._queries
        assert loop is not None and queue is not None  # set by open() before any declaration

        def callback(query: Any) -> None:  # on a Zenoh thread: hand over, never block
            loop.call_soon_threadsafe(queue.put_nowait, (name, query))

        return callback

    async def _serve(self) -> None:
        """Answer each query in a task of its own: an e-stop never waits behind another query."""
        assert self._queries is not None
        replies: set[asyncio.Task[None]] = set()
        while True:
            name, query = await self._queries.get()
            task = asyncio.create_task(self._reply(name, query))
            replies.add(task)
            task.add_done_callback(replies.discard)
            del name, query  # the reply task holds the query now: its end finalises the reply

    async def _reply(self, name: str, query: Any) -> None:
        try:
            reply = await self._answer(name, query)
            own = f"{self.prefix}/status" if name == "status" else f"{self.prefix}/cmd/{name}"
            query.reply(own, json.dumps(reply, default=json_default))  # each reply under its own key
        except Exception:  # a bad query must not end the bus
            log.exception("%s: query %s failed", self.cell_id, name)
        finally:
            del query  # finalises the reply

    async def _answer(self, name: str, query: Any) -> dict[str, Any]:
        state = self.state_of()
        if name == "status":
            return {"schema": SCHEMA, "state": state, "metrics": self.metrics_of(), "wall_time": time.time()}

        def refused(reason: str) -> dict[str, Any]:
            return {"schema": SCHEMA, "accepted": False, "reason": reason, "state": state}

        exact = f"{self.prefix}/cmd/{name}"
        if str(query.key_expr) != exact:  # a wildcard query (pickcell/**) must not run commands
            return refused(f"commands run only from their exact key {exact}, not from {query.key_expr}")
        if name != "estop":  # an e-stop is honoured whatever its payload says
            problem = payload_problem(query.payload.to_bytes() if query.payload is not None else b"")
            if problem:
                return refused(problem)
        if self.on_command is None:
            return refused("no controller attached")
        accepted, reason = await self.on_command(name)
        return {"schema": SCHEMA, "accepted": accepted, "reason": reason, "state": self.state_of()}

    def publish(self, key: str, payload: str) -> None:
        self.publish_bytes(key, payload.encode())

    def publish_bytes(self, key: str, payload: bytes) -> None:
        """Put ``payload`` on ``key``; a lost session is logged once and the cell goes on."""
        publisher = self._publishers.get(key)
        if publisher is None or self.lost:
            return
        try:
            publisher.put(payload)
        except Exception as exc:  # the session is gone (a link loss): never stop the cell for it
            self.lost = True
            log.warning("%s: bus lost (%s); the cell goes on without it", self.cell_id, exc)

    def sever(self) -> None:
        """Lose the session abruptly, as a failed link would (fault injection)."""
        if self._session is not None:
            with contextlib.suppress(Exception):
                self._session.close()

    async def close(self) -> None:
        """Undeclare everything and close the session; safe to call more than once."""
        if self._worker is not None:
            self._worker.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._worker
            self._worker = None
        for entity in self._declared:
            with contextlib.suppress(Exception):
                entity.undeclare()
        self._declared = []
        self._publishers = {}
        if self._session is not None:
            with contextlib.suppress(Exception):  # already closed by a lost link
                self._session.close()
            self._session = None
