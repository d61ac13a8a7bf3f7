"""A loopback YuMi controller for the EGM driver: it speaks EGM over UDP with abb-robot-client's
own protobuf messages (EgmRobot out every 4 ms, EgmSensor in), follows the joint targets it is
sent, and can be told to switch its motors off (a guard stop) or to fall silent (a lost link).
Beside it, a fake of abb-robot-client's RWS object over the same robot state (controller state,
RAPID execution, restart, RAPID persistent variables of PickcellGripper.mod).
"""

from __future__ import annotations

import socket
import sys
import threading
import time
import types
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import pytest
from abb_robot_client._egm_protobuf import egm_pb2


@dataclass
class FakeYumi:
    port: int
    robot_axes_deg: list[float] = field(default_factory=lambda: [0.0] * 6)
    external_deg: list[float] = field(default_factory=lambda: [0.0])
    motors_on: bool = True
    rapid_running: bool = True
    silent: bool = False
    motors_off_after_targets: int | None = None  # scripted guard stop
    targets: int = 0
    period_s: float = 0.004
    starts: int = 0
    variables: dict[str, float] = field(default_factory=dict)
    gripper_width_mm: float = 50.0
    object_width_mm: float | None = None

    def __post_init__(self) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.settimeout(0.001)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self.seq = 0

    def start(self) -> FakeYumi:
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        self._sock.close()

    def _message(self) -> bytes:
        msg = egm_pb2.EgmRobot()
        self.seq += 1
        msg.header.seqno = self.seq
        msg.header.mtype = egm_pb2.EgmHeader.MessageType.Value("MSGTYPE_DATA")
        msg.feedBack.joints.joints.extend(self.robot_axes_deg)
        msg.feedBack.externalJoints.joints.extend(self.external_deg)
        msg.motorState.state = (
            egm_pb2.EgmMotorState.MotorStateType.Value("MOTORS_ON")
            if self.motors_on
            else egm_pb2.EgmMotorState.MotorStateType.Value("MOTORS_OFF")
        )
        msg.rapidExecState.state = (
            egm_pb2.EgmRapidCtrlExecState.RapidCtrlExecStateType.Value("RAPID_RUNNING")
            if self.rapid_running
            else egm_pb2.EgmRapidCtrlExecState.RapidCtrlExecStateType.Value("RAPID_STOPPED")
        )
        return bytes(msg.SerializeToString())

    def _run(self) -> None:
        while not self._stop.is_set():
            if not self.silent:
                self._sock.sendto(self._message(), ("127.0.0.1", self.port))
            deadline = time.monotonic() + self.period_s
            while time.monotonic() < deadline:
                try:
                    data, _ = self._sock.recvfrom(65536)
                except (TimeoutError, BlockingIOError):
                    continue
                sensor = egm_pb2.EgmSensor()
                sensor.ParseFromString(data)
                if not (self.motors_on and self.rapid_running):
                    continue  # a stopped controller ignores targets
                self.targets += 1
                if (
                    self.motors_off_after_targets is not None
                    and self.targets >= self.motors_off_after_targets
                ):
                    self.motors_off_after_targets = None
                    self.motors_on = self.rapid_running = False  # guard stop: RAPID stops too
                    continue
                self.robot_axes_deg = list(sensor.planned.joints.joints)
                self.external_deg = list(sensor.planned.externalJoints.joints)

    # --- the gripper's RAPID side (PickcellGripper.mod), run on each variable write ---

    def rapid_gripper_step(self) -> None:
        v = self.variables
        if v.get("pc_grip_seq", 0) != v.get("pc_grip_done", 0):
            if v.get("pc_grip_cmd") == 1:
                self.gripper_width_mm = float(v.get("pc_grip_arg_mm", 0.0))
            elif v.get("pc_grip_cmd") == 2:
                self.gripper_width_mm = self.object_width_mm or 0.0
            v["pc_grip_width_mm"] = self.gripper_width_mm
            v["pc_grip_holding"] = 1.0 if v.get("pc_grip_cmd") == 2 and self.gripper_width_mm > 1 else 0.0
            v["pc_grip_done"] = v.get("pc_grip_seq", 0)


class ExecState(NamedTuple):
    ctrlexecstate: str
    cycle: str


def install_rws(monkeypatch: pytest.MonkeyPatch, robot: FakeYumi) -> None:
    """A fake ``abb_robot_client.rws`` module whose RWS talks to ``robot``."""

    class RWS:
        def __init__(
            self, base_url: str = "", username: str | None = None, password: str | None = None
        ) -> None:
            self.base_url = base_url

        def get_controller_state(self) -> str:
            return "motoron" if robot.motors_on else "guardstop"

        def get_operation_mode(self) -> str:
            return "AUTO"

        def get_execution_state(self) -> ExecState:
            return ExecState("running" if robot.rapid_running else "stopped", "forever")

        def start(self, cycle: str = "asis", tasks: Any = ("T_ROB1",)) -> None:
            robot.starts += 1
            if robot.motors_on:
                robot.rapid_running = True

        def get_rapid_variable_num(self, var: str, task: str = "T_ROB1") -> float:
            return float(robot.variables.get(var, 0.0))

        def set_rapid_variable_num(self, var: str, val: float, task: str = "T_ROB1") -> None:
            robot.variables[var] = float(val)
            robot.rapid_gripper_step()

    module = types.ModuleType("abb_robot_client.rws")
    module.RWS = RWS  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "abb_robot_client.rws", module)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def degrees(q: np.ndarray) -> tuple[list[float], list[float]]:
    """Our joint order (1, 2, 7, 3, 4, 5, 6) [rad] -> EGM robot axes 1-6 and external axis [deg]."""
    d = np.rad2deg(q)
    return [d[0], d[1], d[3], d[4], d[5], d[6]], [d[2]]
