"""The picture of the one gripper model beside a bin wall: vertical, tilted and flush.

``python -m cell.lab.hand_figure [OUT.png] [--robot ur5]`` draws three cuts across the pick
bin's -y wall, each with a box standing near it and the hand model (palm, fingers, swept along
the approach) where a grasp puts it, with :class:`perception.hand_fit.HandFit`'s verdict on it:
the vertical grasp closing along the wall (its palm meets the wall), the same grasp tilted
about its closing axis (the palm leans off), and a flush grasp closing across the wall (the
wall-side finger runs along it). Geometry and verdicts come from the code the cell runs.
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon, Rectangle

from core import CellLayout
from core.gripper import HandModel, grasp_frame
from motion.robots import robot_spec
from perception.gripper import GraspParams
from perception.hand_fit import BinBounds, HandFit

CORNERS = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))


def _draw_hand(ax: plt.Axes, hand: HandModel, T: np.ndarray, opening: float, colour: str) -> None:
    """The hand's boxes (swept, lighter; and at the grasp) cut onto the world's y-z plane."""
    for sweep, alpha in ((True, 0.15), (False, 0.6)):
        for box in hand.boxes(opening, sweep=sweep):
            pts = (box.centre + box.half * CORNERS) @ T[:3, :3].T + T[:3, 3]
            hull = cv2.convexHull(pts[:, 1:].astype(np.float32)).reshape(-1, 2)
            ax.add_patch(Polygon(hull, closed=True, fc=colour, ec="black", lw=0.6, alpha=alpha))


def figure(out: Path, robot: str = "ur5") -> None:
    """Write the three panels to ``out``."""
    layout = CellLayout()
    b = BinBounds.of(layout.pick_bin)
    hand = HandModel(robot_spec(robot).gripper)
    fit = HandFit(hand, GraspParams(), b)
    wall = b.lo[1]
    x = layout.pick_bin.center[0]
    top = b.floor_z + 0.04
    depth = 0.025  # TCP below the box's top [m]
    p = GraspParams()
    flush_margin = p.flush_wall_margin_m + 2e-4
    thickness = hand.spec.finger_size_m[0]
    flush_opening = 0.030 + p.flush_contact_m + p.contact_margin_m  # a 30 mm box between the fingers
    flush_tcp = wall + flush_margin + thickness + 0.5 * float(hand.modelled_width(np.array(flush_opening)))
    flush_box = flush_tcp - flush_opening / 2 + p.flush_contact_m + 0.015  # its centre [m]
    cases = [
        (
            "vertical, closing along the wall",
            wall + 0.035,
            grasp_frame(np.array([x, wall + 0.035, top - depth]), 0.0),
            0.062,
            None,
        ),
        (
            "tilted 20 deg about the closing axis",
            wall + 0.035,
            grasp_frame(np.array([x, wall + 0.035, top - depth]), 0.0, np.deg2rad(-20.0)),
            0.062,
            None,
        ),
        (
            "flush: closing across the wall",
            flush_box,
            grasp_frame(np.array([x, flush_tcp, top - depth]), np.pi / 2),
            flush_opening,
            p.flush_wall_margin_m,
        ),
    ]
    fig, axes = plt.subplots(1, 3, figsize=(13, 5), sharey=True)
    for ax, (title, box_y, T, opening, margin) in zip(axes, cases, strict=True):
        ax.add_patch(Rectangle((wall - 0.01, 0.0), 0.01, b.rim_z, fc="0.6", ec="black"))  # the wall
        ax.add_patch(Rectangle((wall - 0.01, 0.0), 0.2, b.floor_z, fc="0.6", ec="black"))  # the floor
        ax.add_patch(Rectangle((box_y - 0.015, b.floor_z), 0.03, 0.04, fc="tab:orange", ec="black", zorder=3))
        out_of_bin = bool(fit.outside_bin(T[None], np.array([opening]), margin)[0])
        colour = "tab:red" if out_of_bin else "tab:blue"
        _draw_hand(ax, hand, T, opening, colour)
        verdict = "meets the wall" if out_of_bin else "fits the bin"
        ax.set_title(f"{title}\n{verdict}", color=colour)
        ax.set_xlim(wall - 0.03, wall + 0.17)
        ax.set_ylim(-0.005, 0.28)
        ax.set_aspect("equal")
        ax.set_xlabel("y [m] (across the -y wall)")
    axes[0].set_ylabel("z [m]")
    fig.suptitle(
        f"The one gripper model ({robot}: palm, fingers, swept along the approach) beside a bin wall; "
        "perception and the planner both place it"
    )
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default="docs/hand_model.png")
    parser.add_argument("--robot", default="ur5", choices=("ur5", "baxter", "yumi"))
    args = parser.parse_args()
    figure(Path(args.out), args.robot)
    print(args.out)


if __name__ == "__main__":
    main()
