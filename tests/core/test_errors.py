"""Errors keep their facts as attributes and survive pickling (scenario workers send them back)."""

from __future__ import annotations

import pickle

import pytest

from core import CellError, ConfigError, DriverError, DriverTimeout
from motion.errors import LimitViolation, MotionError, PlanCollision, Unreachable

ERRORS = [
    ConfigError("cell.yaml", "bus.listen", "not an endpoint"),
    DriverError("arm", "connection lost"),
    DriverTimeout("camera", "capture", 2.0),
    MotionError("segment 'lift': Ruckig failed"),
    Unreachable("(0.4, -0.2, 0.1) yaw 0.3", "out of reach"),
    PlanCollision("approach", ("gripper_palm", "cell/pick_bin_wall_x-1"), 0.42),
    LimitViolation("transfer", "shoulder_lift_joint", "velocity", 3.4, 3.14),
]


@pytest.mark.parametrize("error", ERRORS, ids=lambda e: type(e).__name__)
def test_an_error_survives_a_pickle_round_trip_with_its_facts(error: CellError) -> None:
    again = pickle.loads(pickle.dumps(error))
    assert type(again) is type(error)
    assert str(again) == str(error) and again.args == error.args
    facts = {k: v for k, v in vars(error).items() if not k.startswith("_")}
    assert {k: v for k, v in vars(again).items() if not k.startswith("_")} == facts


def test_motion_errors_carry_the_failure_kind_the_controller_records() -> None:
    from core import FailureKind

    assert PlanCollision.kind is FailureKind.PLAN_COLLISION
    assert Unreachable.kind is LimitViolation.kind is FailureKind.UNREACHABLE
