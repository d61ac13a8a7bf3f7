"""The cell's one typed event stream: what happened, in order, for every subscriber.

The controller emits; the journal, the Zenoh bus, the CLI's progress view, the detection images, the
session recording (``--record``) and the lab's ground-truth recorder subscribe. Subscribers are
called synchronously, in the order they subscribed, on the event loop's thread: the journal
subscribes first, so an event is durable before anyone else sees it. A subscriber that must not
stop the cell (the bus, a view, the recording) catches its own errors; one that raises (the
journal failing to write) stops the cell like any other fault.

Times named ``t`` are on the drivers' clock [s] (sim time in simulation).
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from cell.records import AttemptRecord
from core import JointTrajectory, RGBDFrame
from perception.types import Detection


class Ending(enum.StrEnum):
    """How a scene or a session ended."""

    CLEARED = "cleared"  # two healthy frames in a row showed an empty bin
    GAVE_UP = "gave_up"  # the stop rule (consecutive failures) or the attempt cap
    STOPPED = "stopped"  # a stop command, at an attempt boundary
    ESTOPPED = "estopped"  # an emergency stop, from any state
    INTERRUPTED = "interrupted"  # SIGINT or SIGTERM
    FAULT = "fault"  # a device failed (or the controller did)


@dataclass(frozen=True)
class StateChanged:
    """The machine changed state: ``trigger`` (an outcome or a command) led from source to state."""

    trigger: str
    source: str
    state: str
    t: float


@dataclass(frozen=True)
class Calibrated:
    """The empty-bin background was taken from ``frames`` frames."""

    frames: int
    t: float


@dataclass(frozen=True)
class CommandTaken:
    """A command was accepted in ``state``."""

    command: str
    state: str
    t: float


@dataclass(frozen=True)
class Interrupted:
    """A signal (``SIGINT``, ``SIGTERM``) arrived in ``state``; the cell stops as for an e-stop."""

    signal: str
    state: str
    t: float


@dataclass(frozen=True)
class SceneStarted:
    """A scene begins (the bin has been filled, where something other than the controller fills it)."""

    scene: int
    t: float


@dataclass(frozen=True)
class Detected:
    """A frame was perceived (``perception_ms``: compute time of the detection [ms])."""

    frame: RGBDFrame
    detection: Detection
    perception_ms: float


@dataclass(frozen=True)
class AttemptStarted:
    """An attempt begins from this frame and its detection."""

    scene: int
    index: int
    frame: RGBDFrame
    detection: Detection


@dataclass(frozen=True)
class ArmMoving:
    """The arm was sent ``trajectory`` (a plan step or a return to observe, named ``name``),
    starting at ``t``: the joint path it is commanded along, sample times from ``t``."""

    name: str
    trajectory: JointTrajectory
    t: float


@dataclass(frozen=True)
class MotionCut:
    """The motion ``name`` ended at ``t`` before its trajectory did: ``outcome`` is how (a
    protective stop, a stop command, a device error, a cancellation)."""

    name: str
    outcome: str
    t: float


@dataclass(frozen=True)
class AttemptEnded:
    """An attempt was judged: the record is final."""

    scene: int
    record: AttemptRecord


@dataclass(frozen=True)
class SceneEnded:
    """A scene ended; ``how`` says why (an :class:`Ending` value)."""

    scene: int
    cleared: bool
    attempts: int
    duration_s: float
    wall_s: float
    how: Ending
    t: float


@dataclass(frozen=True)
class FaultRaised:
    """A device (or a bug) failed; the arm was commanded to stop before this was emitted."""

    error: str
    type: str
    t: float


@dataclass(frozen=True)
class MetricsUpdated:
    """Rolling session metrics (``SessionMetrics.as_json()``), recomputed after each attempt."""

    metrics: dict[str, Any]


@dataclass(frozen=True)
class SessionEnded:
    """The session is over: how (an :class:`Ending`), after how many scenes."""

    how: Ending
    scenes: int
    t: float


CellEvent = (
    StateChanged
    | Calibrated
    | CommandTaken
    | Interrupted
    | SceneStarted
    | Detected
    | AttemptStarted
    | ArmMoving
    | MotionCut
    | AttemptEnded
    | SceneEnded
    | FaultRaised
    | MetricsUpdated
    | SessionEnded
)
Subscriber = Callable[[CellEvent], None]


@dataclass
class EventStream:
    """Fans every emitted event out to the subscribers, in subscription order."""

    _subscribers: list[Subscriber] = field(default_factory=list)

    def subscribe(self, subscriber: Subscriber) -> Callable[[], None]:
        """Add ``subscriber``; returns a function that removes it again."""
        self._subscribers.append(subscriber)
        return lambda: self._subscribers.remove(subscriber)

    def emit(self, event: CellEvent) -> None:
        for subscriber in list(self._subscribers):
            subscriber(event)
