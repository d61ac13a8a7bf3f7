"""Sim-side pick demo: a 5 cm box at a known pose (from the scene, not perceived), picked and placed.

Behind ``cell motion demo``, the motion benchmark and the per-robot pick-grid test. The box's pose
is ground truth given to the planner on purpose: this exercises motion alone.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from cell.executive.steps import run_plan
from cell.lab.scenario import object_locations
from core import StepName
from core.gripper import HandModel, grasp_frame
from core.layout import CellLayout
from core.transforms import R_from_rpy, quat_xyzw_from_R
from drivers.base import Gripper
from drivers.sim.arm import SimArm
from drivers.sim.objects import ObjectSpec
from drivers.sim.world import SimWorld
from motion.collision import CellCollisionModel, layout_boxes
from motion.kinematics import ArmKinematics
from motion.plan import Carry, PickPlan, PlanParams, plan_pick

BOX_SIZE_M = 0.05
GRID_MARGIN_M = 0.07  # keep grid boxes this far from the bin walls [m]


@dataclass(frozen=True)
class DemoPick:
    """One demo pick: where the box was, what the plan took, where the box ended."""

    position: tuple[float, float]
    yaw: float
    location: str
    phases: list[tuple[str, float]]
    plan_wall_s: float
    motion_sim_s: float
    holding: bool
    cycle_sim_s: float = 0.0  # from the first step's start to the last step's end, sim [s]
    plan: PickPlan | None = None


def grid_poses(layout: CellLayout, yaws: tuple[float, ...] = (0.0, 0.8)) -> list[tuple[float, float, float]]:
    """The 3 x 3 grid over the pick bin (GRID_MARGIN_M from the walls), at each yaw."""
    b = layout.pick_bin
    ox, oy = b.inner_size[0] / 2 - GRID_MARGIN_M, b.inner_size[1] / 2 - GRID_MARGIN_M
    return [
        (b.center[0] + ix * ox, b.center[1] + iy * oy, yaw)
        for ix in (-1, 0, 1)
        for iy in (-1, 0, 1)
        for yaw in yaws
    ]


class PickDemo:
    """Plans and runs picks of a box placed by hand in the sim world."""

    def __init__(
        self,
        world: SimWorld,
        arm: SimArm,
        gripper: Gripper,
        layout: CellLayout,
        plan_params: PlanParams,
        force_n: float,
    ) -> None:
        self.world, self.arm, self.gripper = world, arm, gripper
        self.layout, self.plan_params, self.force_n = layout, plan_params, force_n
        self.kin = ArmKinematics(arm.spec, arm.T_world_base)
        self.hand = HandModel(arm.spec.gripper, approach_m=plan_params.pregrasp_height_m)
        self.collision = CellCollisionModel(self.kin, layout_boxes(layout), self.hand)
        self.box_name = ""  # the box placed last (ground truth names it)

    def place_box(self, x: float, y: float, yaw: float, rebuild: bool = True) -> None:
        """Rebuild the world (unless not ``rebuild``: the arm stays where it is) and set a 5 cm
        box on the pick bin's floor."""
        if rebuild:
            self.world.rebuild()
        floor = self.layout.pick_bin.floor_thickness
        self.box_name = f"box_5cm_{len(self.world.scene_objects)}"  # one name per box in the world
        spec = ObjectSpec(self.box_name, "box", "box", (BOX_SIZE_M,) * 3, "", (0.9, 0.35, 0.2, 1.0))
        self.world.spawn(
            spec, np.array([x, y, floor + BOX_SIZE_M / 2]), quat_xyzw_from_R(R_from_rpy((0, 0, yaw)))
        )
        self.world.settle(1.0)

    async def plan(self, x: float, y: float, yaw: float) -> PickPlan:
        q = (await self.arm.joint_state()).position
        top = self.layout.pick_bin.floor_thickness + BOX_SIZE_M
        place = self.layout.place_bin
        depth = 0.02
        carry = Carry.of(self.layout, (BOX_SIZE_M * np.sqrt(2),) * 2, BOX_SIZE_M - depth, 0.0)
        return plan_pick(
            self.kin,
            self.collision,
            q,
            grasp_frame(np.array([x, y, top - depth]), yaw),
            BOX_SIZE_M + 0.02,
            np.array([place.center[0], place.center[1], 0.05]),
            self.plan_params,
            carry,
            await self.gripper.width(),
        )

    async def pick(
        self, x: float, y: float, yaw: float, rebuild: bool = True, retreat: bool = True
    ) -> DemoPick:
        """Place the box, plan from its true pose, execute, and report where it ended.

        ``rebuild``: a fresh world with the arm at observe (else the arm starts where it is and
        earlier boxes stay where they are); ``retreat``: end back at observe (else at the release,
        as the cell does when it knows its next grasp).
        """
        self.place_box(x, y, yaw, rebuild)
        t0 = time.perf_counter()
        plan = await self.plan(x, y, yaw)
        plan_wall = time.perf_counter() - t0
        steps = plan.steps if retreat else [s for s in plan.steps if s.name != StepName.RETREAT]
        start = self.world.now
        run = await run_plan(
            replace(plan, steps=steps), self.arm, self.gripper, self.force_n, lambda: self.world.now
        )
        box = object_locations(self.world)[self.box_name]  # the box just placed, scored
        return DemoPick(
            (x, y),
            yaw,
            box,
            [(p.name, p.duration_s) for p in run],
            plan_wall,
            plan.motion_time_s,
            any(p.grip is not None and p.grip.holding for p in run),
            self.world.now - start,
            plan,
        )
