"""IK reaches top-down poses over each cell's pick bin: FK(IK(x)) within 1 mm and 0.5 degree."""

from __future__ import annotations

from functools import cache

import numpy as np
import pinocchio as pin
import pytest

from cell.config import load_config
from core.transforms import T_from_xyz_rpy
from motion.errors import Unreachable
from motion.ik import solve_top_down, top_down
from motion.kinematics import ArmKinematics
from motion.robots import robot_spec
from tests.conftest import REPO

ROBOTS = ("ur5", "baxter", "yumi")


@cache
def cell(robot: str) -> tuple[ArmKinematics, object]:
    config = load_config(REPO / "configs" / f"{robot}_sim.yaml")
    arm = config.drivers["arm"].params
    kin = ArmKinematics(robot_spec(robot), T_from_xyz_rpy(arm.base_xyz, arm.base_rpy))  # type: ignore[attr-defined]
    return kin, config.layout


def rotation_error_deg(A: np.ndarray, B: np.ndarray) -> float:
    cos = (np.trace(A[:3, :3].T @ B[:3, :3]) - 1) / 2
    return float(np.degrees(np.arccos(np.clip(cos, -1, 1))))


@pytest.mark.parametrize("robot", ROBOTS)
def test_fk_of_ik_matches_a_grid_of_top_down_poses(robot: str) -> None:
    kin, layout = cell(robot)
    b = layout.pick_bin  # type: ignore[attr-defined]
    q0 = np.array(kin.spec.observe)
    for dx in (-0.06, 0.0, 0.06):
        for dy in (-0.05, 0.0, 0.05):
            for z in (0.03, 0.12):
                for yaw in (-1.0, 0.4):
                    target = np.array([b.center[0] + dx, b.center[1] + dy, z])
                    q, used_yaw = solve_top_down(kin, target, yaw, q0, [np.array(kin.spec.home)])
                    T = kin.fk(q)
                    assert np.linalg.norm(T[:3, 3] - target) < 1e-3
                    assert rotation_error_deg(T, top_down(target, used_yaw)) < 0.5
                    assert np.isclose(np.cos(2 * (used_yaw - yaw)), 1.0)  # yaw or yaw + pi
                    assert np.all(q >= kin.limits.lower - 1e-9) and np.all(q <= kin.limits.upper + 1e-9)


@pytest.mark.parametrize("robot", ROBOTS)
def test_target_beyond_reach_raises_unreachable_with_the_reason(robot: str) -> None:
    kin, _ = cell(robot)
    with pytest.raises(Unreachable) as info:
        solve_top_down(kin, np.array([3.0, 3.0, 0.1]), 0.0, np.array(kin.spec.observe))
    assert "did not converge" in info.value.reason
    assert "(3.000, 3.000, 0.100)" in info.value.target


def test_yaw_symmetry_keeps_the_wrist_near_its_current_angle() -> None:
    kin, layout = cell("ur5")
    b = layout.pick_bin  # type: ignore[attr-defined]
    q0 = np.array(kin.spec.observe)
    target = np.array([b.center[0], b.center[1], 0.1])
    q_a, _yaw_a = solve_top_down(kin, target, 0.2, q0)
    q_b, _yaw_b = solve_top_down(kin, target, 0.2 + np.pi, q0)
    # Both requests are the same grasp: the solver returns the same joints either way.
    np.testing.assert_allclose(q_a, q_b, atol=1e-3)
    assert abs(q_a[-1] - q0[-1]) <= np.pi / 2 + 0.2


@pytest.mark.parametrize("robot", ROBOTS)
def test_the_ik_step_pose_and_jacobian_match_fk_and_finite_differences(robot: str) -> None:
    """One forward pass gives the IK both its error and its step: the TCP pose it returns is FK's,
    and each Jacobian column (the TCP's own frame) is the pose's change per radian of that joint."""
    kin, _ = cell(robot)
    rng = np.random.default_rng(3)
    lo, hi = np.maximum(kin.limits.lower, -np.pi), np.minimum(kin.limits.upper, np.pi)
    for _ in range(3):
        q = rng.uniform(lo, hi)
        pose, J = kin.pose_and_jacobian(q)
        np.testing.assert_allclose(kin.T_world_base @ pose.homogeneous, kin.fk(q), atol=1e-12)
        for j in range(kin.n):
            dq = np.zeros(kin.n)
            dq[j] = 1e-6
            moved, _ = kin.pose_and_jacobian(q + dq)
            twist = pin.log6(pose.actInv(moved)).vector / 1e-6
            np.testing.assert_allclose(twist, J[:, j], atol=1e-4)
