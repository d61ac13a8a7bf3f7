"""SIGINT and SIGTERM for the whole of a session, from before its folder exists to its summary.

Outside the event loop (creating the session, tearing it down, writing the summary) a signal is
only recorded: nothing moves then, and the session ends with what was recorded. Inside the loop
the latch hands each signal to the session's callback (which stops the arm through the
controller); leaving the loop puts the recording handler back, where asyncio would restore the
defaults. Outside the main thread (a test calling in from a worker thread) nothing is installed.
"""

from __future__ import annotations

import asyncio
import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from types import FrameType
from typing import Any

SIGNALS = (signal.SIGINT, signal.SIGTERM)
Handler = Callable[[int, FrameType | None], Any]


@contextlib.contextmanager
def handling(signals: tuple[signal.Signals, ...], handler: Handler) -> Iterator[None]:
    """``handler`` for ``signals`` within the block, the handlers from before it after it."""
    previous = {sig: signal.signal(sig, handler) for sig in signals}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


class SignalLatch:
    """Records the first signal of a session; calls ``on_signal`` for each while in the loop."""

    def __init__(self) -> None:
        self.first: str | None = None  # the first signal's name
        self.count = 0
        self._previous: dict[signal.Signals, Any] = {}

    def __enter__(self) -> SignalLatch:
        if threading.current_thread() is threading.main_thread():
            for sig in SIGNALS:
                self._previous[sig] = signal.signal(sig, self._record)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)

    def _record(self, signum: int, frame: FrameType | None = None) -> None:
        self.count += 1
        self.first = self.first or signal.Signals(signum).name

    @contextlib.contextmanager
    def in_loop(self, on_signal: Callable[[signal.Signals], None]) -> Iterator[None]:
        """Within the running loop, each signal is recorded and handed to ``on_signal``."""
        if not self._previous:
            yield
            return
        loop = asyncio.get_running_loop()

        def handle(sig: signal.Signals) -> None:
            self._record(sig)
            on_signal(sig)

        for sig in SIGNALS:
            loop.add_signal_handler(sig, handle, sig)
        try:
            yield
        finally:
            for sig in SIGNALS:
                loop.remove_signal_handler(sig)
                signal.signal(sig, self._record)  # asyncio restored the defaults: record again
