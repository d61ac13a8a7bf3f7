"""The picture of pushes in the sim: before and after, the push drawn where it goes.

``python -m cell.lab.push_figure [OUT.png] [--config configs/ur5_sim.yaml]`` spawns, in the
config's sim cell, a box lying against a wall, a pair of boxes pressed together and a 2 x 2
block of packed boxes, plans each one's best push with :class:`perception.push.PushPlanner` (as
the ladder's ``push`` rung does), checks it with the planner and runs it through the driver
interfaces, then shows the camera's frame before (the push as an arrow, its start as a dot) and
after, with the grasps the detector finds in each. Everything drawn comes from the code the cell
runs.
"""

from __future__ import annotations

import argparse
import asyncio
from pathlib import Path

import cv2
import numpy as np

from cell.config import load_config
from cell.executive.steps import run_plan
from cell.hand import config_hand
from cell.hardware import connected
from cell.lab.sim_tools import _empty_bin_background, _sim_parts
from core import RGBDFrame
from core.gripper import grasp_frame
from drivers.sim.arm import SimArm
from drivers.sim.objects import ObjectSpec
from motion.collision import CellCollisionModel, layout_boxes
from motion.kinematics import ArmKinematics
from motion.push_plan import plan_push
from perception.geometry import project
from perception.pipeline import GraspDetector
from perception.push import Push, PushPlanner
from perception.viz import annotate

ARROW = (0, 200, 255)  # BGR
PACKED_BOX_M = (0.055, 0.04, 0.03)  # the gap drag's block: boxes40's boxes [m] ...
PACKED_GAP_M = 0.012  # ... 12 mm apart, in a 2 x 2 block [m]


def _pixel(frame: RGBDFrame, p: np.ndarray) -> tuple[int, int]:
    T_cw = np.linalg.inv(frame.T_world_camera)
    uv = project((T_cw[:3, :3] @ p + T_cw[:3, 3])[None], frame.intrinsics)[0]
    return round(float(uv[0])), round(float(uv[1]))


def _panel(frame: RGBDFrame, image: np.ndarray, push: Push | None, title: str) -> np.ndarray:
    out = image.copy()
    if push is not None:
        a, b = _pixel(frame, push.start), _pixel(frame, push.end)
        cv2.arrowedLine(out, a, b, ARROW, 3, tipLength=0.3)
        cv2.circle(out, a, 5, ARROW, -1)
    out = cv2.copyMakeBorder(out[95:470, 110:530], 30, 0, 0, 0, cv2.BORDER_CONSTANT, value=(40, 40, 40))
    cv2.putText(out, title, (10, 21), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default="docs/push.png")
    parser.add_argument("--config", default="configs/ur5_sim.yaml")
    args = parser.parse_args(argv)
    config = load_config(args.config)
    drivers, world = _sim_parts(config)
    arm, gripper = drivers.arm, drivers.gripper
    if not isinstance(arm, SimArm) or gripper is None:
        raise SystemExit(f"{args.config}: the push figure needs the sim arm and gripper")
    b = config.layout.pick_bin
    x_wall, floor = b.center[0] - b.inner_size[0] / 2, b.floor_thickness
    red, green = (0.8, 0.15, 0.1, 1.0), (0.1, 0.7, 0.2, 1.0)
    scenes = {
        "wall drag": [
            (
                ObjectSpec("box", "box", "box", (0.04, 0.10, 0.04), "", red),
                (x_wall + 0.0205, b.center[1], floor + 0.021),
            )
        ],
        "boundary shear": [
            (
                ObjectSpec("a", "box", "box", (0.05, 0.09, 0.04), "", red),
                (b.center[0] - 0.0255, b.center[1], floor + 0.021),
            ),
            (
                ObjectSpec("b", "box", "box", (0.05, 0.09, 0.04), "", green),
                (b.center[0] + 0.0255, b.center[1], floor + 0.021),
            ),
        ],
        "gap drag": [
            (
                ObjectSpec(f"box_{i}", "box", "box", PACKED_BOX_M, "", green),
                (
                    b.center[0] + sx * (PACKED_BOX_M[0] + PACKED_GAP_M) / 2,
                    b.center[1] + sy * (PACKED_BOX_M[1] + PACKED_GAP_M) / 2,
                    floor + PACKED_BOX_M[2] / 2 + 0.001,
                ),
            )
            for i, (sx, sy, colour) in enumerate(
                ((-1, -1, red), (-1, 1, green), (1, -1, green), (1, 1, green))
            )
        ],
    }

    async def run() -> list[np.ndarray]:
        async with connected(drivers):
            camera = drivers.camera
            background = await _empty_bin_background(world, camera, config)
            params = config.perception.model_copy(update={"scorer": "heuristic"})
            hand = config_hand(config)
            detector = GraspDetector(params, background, hand, b)
            planner = PushPlanner(detector.fit, config.perception.push, background.depth)
            kin = ArmKinematics(arm.spec, arm.T_world_base)
            collision = CellCollisionModel(kin, layout_boxes(config.layout), hand)
            rows = []
            for name, objects in scenes.items():
                world.rebuild()
                for spec, xyz in objects:
                    world.spawn(spec, np.array(xyz), np.array([0.0, 0.0, 0.0, 1.0]))
                world.settle(2.0)
                before = await camera.capture()
                detection = detector.detect(before)
                target = max(detection.regions, key=lambda r: r.height)
                chosen = None
                for push in planner.pushes(before, detection.regions, target):
                    q = (await arm.joint_state()).position
                    T = grasp_frame(push.start, push.yaw, push.tilt)
                    plan = plan_push(kin, collision, q, T, push.end, config.motion)
                    await run_plan(plan, arm, gripper, 40.0, lambda: world.now)
                    chosen = push
                    break
                world.settle(1.0)
                after = await camera.capture()
                shown = [
                    _panel(before, annotate(before, detection, scale=1), chosen, f"{name}: before"),
                    _panel(after, annotate(after, detector.detect(after), scale=1), None, f"{name}: after"),
                ]
                rows.append(np.hstack(shown))
            return rows

    rows = asyncio.run(run())
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(args.out, np.vstack(rows))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
