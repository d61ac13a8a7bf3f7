"""A fake of ur_rtde's own objects (rtde_control, rtde_receive, rtde_io, dashboard_client), for
testing the UR driver without a robot: same classes, same methods, one scripted robot behind them.

What it reproduces of the real library and controller: blocking calls return False once the robot
is protectively stopped; the dashboard refuses to unlock a protective stop within
``unlock_refusal_s`` of it (5 s on a real UR); a lost link makes ``isConnected`` False and motion
calls fail; the control script must be re-uploaded after a stop before servoJ works again.
"""

from __future__ import annotations

import datetime
import sys
import time
import types
from dataclasses import dataclass, field

import pytest


@dataclass
class FakeUrRobot:
    q: list[float] = field(default_factory=lambda: [0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
    reachable: bool = True
    connected: bool = True
    protective: bool = False
    stopped_at: float = 0.0
    script_running: bool = True
    speed_slider: float = 1.0
    unlock_refusal_s: float = 5.0
    protective_after_servos: int | None = None  # scripted: stop at the n-th servoJ
    disconnect_after_servos: int | None = None
    servos: int = 0
    servo_stops: int = 0
    watchdog_hz: float | None = None
    watchdog_kicks: int = 0
    unlock_attempts: int = 0
    log: list[str] = field(default_factory=list)

    def protective_stop(self) -> None:
        self.protective, self.stopped_at, self.script_running = True, time.monotonic(), False


def modules_for(robot: FakeUrRobot) -> dict[str, types.ModuleType]:
    """The four ur_rtde modules, bound to ``robot``."""

    class RTDEControlInterface:
        def __init__(self, hostname: str, frequency: float = -1.0, *args: object) -> None:
            if not robot.reachable:
                raise RuntimeError(f"One of the RTDE input registers are already in use! ({hostname})")
            robot.log.append(f"control {hostname} {frequency}")
            robot.script_running = not robot.protective  # the constructor uploads the control script

        def isConnected(self) -> bool:
            return robot.connected

        def setWatchdog(self, min_frequency: float = 10.0) -> bool:
            robot.watchdog_hz = min_frequency
            return True

        def kickWatchdog(self) -> bool:
            robot.watchdog_kicks += 1
            return robot.connected

        def initPeriod(self) -> datetime.timedelta:
            return datetime.timedelta(0)

        def waitPeriod(self, t: datetime.timedelta) -> None:
            return None

        def servoJ(
            self, q: list[float], speed: float, acc: float, t: float, look: float, gain: float
        ) -> bool:
            robot.servos += 1
            if robot.disconnect_after_servos is not None and robot.servos >= robot.disconnect_after_servos:
                robot.connected = False
            if robot.protective_after_servos is not None and robot.servos >= robot.protective_after_servos:
                robot.protective_after_servos = None
                robot.protective_stop()
            if not robot.connected or robot.protective or not robot.script_running:
                return False
            robot.q = list(q)
            return True

        def servoStop(self, a: float = 10.0) -> bool:
            robot.servo_stops += 1
            return robot.connected

        def stopScript(self) -> None:
            robot.script_running = False

        def reuploadScript(self) -> bool:
            robot.script_running = robot.connected and not robot.protective
            return robot.script_running

        def disconnect(self) -> None:
            robot.log.append("control disconnect")

    class RTDEReceiveInterface:
        def __init__(self, hostname: str, frequency: float = -1.0, *args: object) -> None:
            if not robot.reachable:
                raise RuntimeError(f"Timeout connecting to UR dashboard server ({hostname})")

        def isConnected(self) -> bool:
            return robot.connected

        def getActualQ(self) -> list[float]:
            return list(robot.q)

        def getActualQd(self) -> list[float]:
            return [0.0] * 6

        def isProtectiveStopped(self) -> bool:
            return robot.protective

        def getSpeedScaling(self) -> float:
            return robot.speed_slider

        def disconnect(self) -> None:
            robot.log.append("receive disconnect")

    class RTDEIOInterface:
        def __init__(self, hostname: str, *args: object) -> None: ...

        def setSpeedSlider(self, speed: float) -> bool:
            robot.speed_slider = speed
            return True

    class DashboardClient:
        def __init__(self, hostname: str, port: int = 29999, verbose: bool = False) -> None: ...

        def connect(self, timeout_ms: int = 2000) -> None: ...

        def disconnect(self) -> None: ...

        def closeSafetyPopup(self) -> None: ...

        def unlockProtectiveStop(self) -> None:
            robot.unlock_attempts += 1
            if time.monotonic() - robot.stopped_at < robot.unlock_refusal_s:
                raise RuntimeError(
                    "Cannot unlock protective stop until 5s after occurrence. "
                    "Always inspect cause of protective stop before unlocking"
                )
            robot.protective = False

        def polyscopeVersion(self) -> str:
            return "URSoftware 3.15.7.106331 (Mar 03 2022)"

        def getSerialNumber(self) -> str:
            return "2019300001"

        def getRobotModel(self) -> str:
            return "UR5"

        def safetystatus(self) -> str:
            return "Safetystatus: PROTECTIVE_STOP" if robot.protective else "Safetystatus: NORMAL"

    out = {}
    for name, cls in (
        ("rtde_control", RTDEControlInterface),
        ("rtde_receive", RTDEReceiveInterface),
        ("rtde_io", RTDEIOInterface),
        ("dashboard_client", DashboardClient),
    ):
        module = types.ModuleType(name)
        setattr(module, cls.__name__, cls)
        out[name] = module
    return out


def install(monkeypatch: pytest.MonkeyPatch, robot: FakeUrRobot) -> None:
    """Put the fake modules where ``import rtde_control`` finds them, for this test only."""
    for name, module in modules_for(robot).items():
        monkeypatch.setitem(sys.modules, name, module)
