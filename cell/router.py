"""``cell router``: a Zenoh router for a fleet of cells, on loopback unless told otherwise.

Each cell of a fleet is a Zenoh client of the router (``bus.mode: client``, or ``cell run
--connect``) and listens on nothing, so any number of cells share a host without a port between
them; monitors and ``cell cmd`` connect to the router and reach every cell through it, each
command under its own cell's keys (docs/scale.md). Production fleets may run Eclipse's ``zenohd``
instead: the cells cannot tell the difference.
"""

from __future__ import annotations

import sys
import threading
import types
from collections.abc import Sequence
from typing import Any

import zenoh

from cell.bus import PEER_LISTEN, BusParams, exposure_warning, with_endpoints
from cell.monitor import cell_of
from cell.signals import SIGNALS, handling
from core.errors import DriverError

CELL_KEYS = "pickcell/*"


def router_config(listen: Sequence[str], zenoh_config: str | None = None) -> zenoh.Config:
    """A router's Zenoh config: the optional JSON5 file (credentials, TLS, other routers to
    connect to), then its listen endpoints; multicast scouting off (cells name their router)."""
    config = zenoh.Config.from_file(zenoh_config) if zenoh_config else zenoh.Config()
    return with_endpoints(config, "router", listen, None)


def open_router(listen: Sequence[str], zenoh_config: str | None = None) -> Any:
    """The router's session.

    Raises:
        DriverError: It could not open (a taken port, a bad endpoint or config file).
    """
    try:
        return zenoh.open(router_config(listen, zenoh_config))
    except Exception as exc:  # zenoh raises its own error type with the reason
        raise DriverError("router", f"Zenoh router did not open on {list(listen)}: {exc}") from None


def announce(sample: Any) -> None:
    """One line as a cell's liveliness token comes or goes (on a Zenoh thread)."""
    cell = cell_of(str(sample.key_expr))
    print(f"{'joined' if sample.kind == zenoh.SampleKind.PUT else 'gone'}: {cell}", flush=True)


def run_router(
    listen: Sequence[str] = PEER_LISTEN, zenoh_config: str | None = None, duration_s: float | None = None
) -> int:
    """Route until SIGINT or SIGTERM (or for ``duration_s`` [s]); print where cells connect."""
    warning = exposure_warning(BusParams(listen=tuple(listen), zenoh_config=zenoh_config))
    if warning is not None:
        print(f"warning: router: {warning}", file=sys.stderr)
    session = open_router(listen, zenoh_config)
    stop = threading.Event()

    def on_signal(signum: int, frame: types.FrameType | None) -> None:
        stop.set()

    with handling(SIGNALS, on_signal):
        cells = session.liveliness().declare_subscriber(f"{CELL_KEYS}/alive", announce, history=True)
        try:
            endpoints = " ".join(f"--connect {e}" for e in listen)
            print(f"router on {list(listen)}: cells, monitors and cell cmd join with {endpoints}", flush=True)
            stop.wait(duration_s)
        finally:
            cells.undeclare()
            session.close()
    return 0
