"""The release's joints: a yaw off the way back to observe where only such a yaw is out of view."""

from __future__ import annotations

import numpy as np

from core.gripper import grasp_frame
from motion.ik import solve_grasp
from motion.plan import PlanParams
from motion.release import release_joints
from tests.motion.test_ik import cell
from tests.motion.test_plan import rig_place


def _hand_yaw(kin, q: np.ndarray) -> float:  # type: ignore[no-untyped-def]
    """The closing direction's yaw at joints ``q``, modulo the hand's half turn [rad]."""
    T = kin.fk(q)
    return float(np.arctan2(T[1, 0], T[0, 0]) % np.pi)


def test_a_release_out_of_view_only_off_the_way_to_observe_is_found() -> None:
    kin, layout = cell("ur5")
    params = PlanParams()
    observe = np.array(kin.spec.observe)
    seeds = [np.array(kin.spec.home), observe]
    grasp_yaw = 0.3
    grasp = grasp_frame(np.array([*layout.pick_bin.center, 0.05]), grasp_yaw)
    q_grasp, _ = solve_grasp(kin, grasp, observe, seeds)
    above = rig_place(layout) + np.array([0.0, 0.0, params.place_height_m])
    T_obs = kin.fk(observe)
    neutral = float(np.arctan2(T_obs[1, 0], T_obs[0, 0]))
    turn = (neutral - grasp_yaw + np.pi / 2) % np.pi - np.pi / 2  # the yaws tried first span this
    # "Out of view" only in the middle of the half turn's other arc: at least pi/4 off every yaw
    # between the grasp's and observe's, and wider than the whole half turn's steps.
    away = neutral + np.sign(turn) * (np.pi - abs(turn)) / 2

    def clear(q: np.ndarray) -> bool:
        return abs((_hand_yaw(kin, q) - away + np.pi / 2) % np.pi - np.pi / 2) < 0.2

    plain = release_joints(kin, above, q_grasp, grasp_yaw, seeds, params)
    assert not clear(plain)
    chosen = release_joints(kin, above, q_grasp, grasp_yaw, seeds, params, clear)
    assert clear(chosen)
    np.testing.assert_allclose(kin.fk(chosen)[:3, 3], above, atol=1e-3)  # still over the place bin
