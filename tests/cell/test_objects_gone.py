"""One object split into several regions leaves the bin as one object; two objects as two.

Synthetic frames first (known depth, regions found by the real detector, split by colour), then
compound parts of our own making in the sim: multi-link URDFs whose links carry different colours,
so the detector's colour cut splits their top view, rendered by the sim camera. Ground truth is
used only to take objects out of the world.
"""

from __future__ import annotations

import asyncio
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

from cell.camera_view import objects_gone
from cell.config import load_config
from cell.hand import config_hand
from cell.hardware import build_drivers
from cell.lab.sim_tools import _empty_bin_background
from core import RGBDFrame
from drivers.sim import SimKinectCamera, SimWorld
from drivers.sim.objects import ObjectSpec
from perception.background import BackgroundModel, DepthBackground
from perception.pipeline import GraspDetector, PerceptionParams
from perception.types import Detection
from tests.conftest import UR5_SIM
from tests.perception.synthetic import FLOOR, HAND, T_DOWN, K, floor

SHAPE = (480, 640)
PX_M = FLOOR / K.fx  # one pixel on the bin floor [m]
RED, BLUE, GREY = (200, 40, 40), (40, 40, 200), (128, 128, 128)
HEURISTIC = PerceptionParams(scorer="heuristic")  # ranking does not matter here; no network


# --- synthetic frames ------------------------------------------------------------------------


@dataclass
class Scene:
    """A synthetic frame being drawn: height above the floor [m] and colour per pixel."""

    height: npt.NDArray[np.float64]
    rgb: npt.NDArray[np.uint8]

    @classmethod
    def empty(cls) -> Scene:
        return cls(np.zeros(SHAPE), np.full((*SHAPE, 3), GREY, np.uint8))

    def box(
        self, u: tuple[int, int], v: tuple[int, int], height: float, colour: tuple[int, int, int]
    ) -> Scene:
        """A flat top over columns ``u`` and rows ``v`` (half-open, [px]) at ``height`` [m]."""
        self.height[v[0] : v[1], u[0] : u[1]] = height
        self.rgb[v[0] : v[1], u[0] : u[1]] = colour
        return self

    def frame(self) -> RGBDFrame:
        return RGBDFrame(self.rgb, (FLOOR - self.height).astype(np.float32), K, T_DOWN, 0.0, 0)


BACKGROUND = DepthBackground([RGBDFrame(Scene.empty().rgb, floor(), K, T_DOWN, 0.0, 0)])


def detect(scene: Scene) -> Detection:
    return GraspDetector(HEURISTIC, BACKGROUND, HAND).detect(scene.frame())


def label_at(detection: Detection, u: int, v: int) -> int:
    """Label of the region covering pixel (u, v)."""
    for r in detection.regions:
        x, y, w, h = r.bbox
        if x <= u < x + w and y <= v < y + h and r.mask[v - y, u - x]:
            return r.label
    raise AssertionError(f"no region at ({u}, {v})")


def gone(before: Scene, after: Scene, grasped_at: tuple[int, int]) -> tuple[int, int]:
    """Objects gone between two synthetic frames, with and without the frame's heights."""
    detection = detect(before)
    grasped = label_at(detection, *grasped_at)
    height = (BACKGROUND.depth - before.frame().depth).astype(np.float32)
    height_after = (BACKGROUND.depth - after.frame().depth).astype(np.float32)
    later = detect(after)
    return objects_gone(detection, later, grasped, SHAPE, height, height_after), objects_gone(
        detection, later, grasped, SHAPE
    )


def l_plate(scene: Scene, tilt_deg: float = 0.0) -> Scene:
    """An L plate 30 mm high: a red arm along u and a blue arm down from its right end, the
    whole plate optionally tilted about the image u axis (rising with v)."""
    scene.box((260, 350), (220, 250), 0.03, RED).box((320, 350), (250, 320), 0.03, BLUE)
    rows = np.arange(SHAPE[0], dtype=np.float64)[:, None] - 220
    on = scene.height > 0
    scene.height = np.where(on, scene.height + np.tan(np.deg2rad(tilt_deg)) * rows * PX_M, 0.0)
    return scene


@pytest.mark.parametrize("tilt_deg", [0.0, 30.0])
def test_an_l_plate_split_by_its_colours_leaves_as_one_object(tilt_deg: float) -> None:
    before = l_plate(Scene.empty(), tilt_deg)
    assert len(detect(before).regions) == 2  # the colour cut splits it: the case at hand
    assert gone(before, Scene.empty(), (280, 235)) == (1, 2)


@pytest.mark.parametrize("wall_px", [0, 6])
def test_a_low_box_against_a_taller_one_leaves_as_two_objects(wall_px: int) -> None:
    """The taller box's side shows as ``wall_px`` columns rising from the low top to its own."""
    before = (
        Scene.empty()
        .box((250, 320), (210, 270), 0.045, RED)
        .box((320 + wall_px, 380), (210, 270), 0.025, BLUE)
    )
    before.height[210:270, 320 : 320 + wall_px] = np.linspace(0.045, 0.025, wall_px, endpoint=False)
    before.rgb[210:270, 320 : 320 + wall_px] = RED
    assert len(detect(before).regions) == 2
    assert gone(before, Scene.empty(), (280, 240)) == (2, 2)


def test_a_split_plate_and_a_separate_box_count_what_left() -> None:
    before = l_plate(Scene.empty()).box((420, 470), (250, 300), 0.04, RED)
    assert gone(before, Scene.empty(), (280, 235))[0] == 2
    assert gone(before, Scene.empty().box((420, 470), (250, 300), 0.04, RED), (280, 235))[0] == 1


def test_a_small_lower_piece_next_to_the_picked_object_is_part_of_it() -> None:
    """A mug's handle, a mesh's lower part: seen as a small region of its own, 3 px off the
    picked one and 25 mm lower, it leaves with it and is not a second object; a box of the same
    small size 60 px away that leaves too is one."""
    body = Scene.empty().box((250, 300), (220, 270), 0.06, RED)
    with_piece = body.box((303, 318), (235, 250), 0.035, BLUE)
    assert len(detect(with_piece).regions) == 2
    assert gone(with_piece, Scene.empty(), (270, 240))[0] == 1
    apart = Scene.empty().box((250, 300), (220, 270), 0.06, RED).box((360, 375), (235, 250), 0.035, BLUE)
    assert gone(apart, Scene.empty(), (270, 240))[0] == 2


def test_a_fleck_that_flickers_away_is_no_second_object() -> None:
    """A 10 x 10 px region (1.6 cm^2: no object a gripper holds is so small) that is gone in
    the next frame, far from the picked box, leaves the count at one."""
    before = Scene.empty().box((250, 300), (220, 270), 0.05, RED).box((400, 410), (300, 310), 0.03, BLUE)
    assert len(detect(before).regions) == 2
    assert gone(before, Scene.empty(), (270, 240))[0] == 1


# --- compound parts in the sim ---------------------------------------------------------------

Link = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]
# (size [m], offset of its centre from the first link's [m], rgb): the first link is the base, whose
# colour the sim world overrides with the spec's; the others keep theirs.
L_PROFILE: list[Link] = [
    ((0.09, 0.03, 0.03), (0.0, 0.0, 0.0), (1, 0, 0)),
    ((0.03, 0.05, 0.03), (0.03, 0.04, 0.0), (0, 0, 1)),
]
T_PROFILE: list[Link] = [
    ((0.09, 0.03, 0.03), (0.0, 0.0, 0.0), (1, 0, 0)),
    ((0.03, 0.05, 0.03), (0.0, 0.04, 0.0), (0, 0, 1)),
]
FLAT_DUMBBELL: list[Link] = [  # two square ends on a narrower bar, all one height
    ((0.05, 0.025, 0.03), (0.0, 0.0, 0.0), (1, 0, 0)),
    ((0.04, 0.04, 0.03), (-0.045, 0.0, 0.0), (0, 0, 1)),
    ((0.04, 0.04, 0.03), (0.045, 0.0, 0.0), (0, 1, 0)),
]


def write_urdf(path: Path, links: list[Link]) -> Path:
    """A rigid multi-link URDF of boxes joined by fixed joints, each link its own colour."""

    def link(i: int, size: tuple[float, float, float], rgb: tuple[float, float, float]) -> str:
        box = f'<geometry><box size="{size[0]} {size[1]} {size[2]}"/></geometry>'
        colour = f'<material name="m{i}"><color rgba="{rgb[0]} {rgb[1]} {rgb[2]} 1"/></material>'
        return (
            f'<link name="l{i}"><inertial><mass value="0.05"/>'
            '<inertia ixx="2e-5" ixy="0" ixz="0" iyy="2e-5" iyz="0" izz="2e-5"/></inertial>'
            f"<visual>{box}{colour}</visual><collision>{box}</collision></link>"
        )

    parts = [link(i, size, rgb) for i, (size, _, rgb) in enumerate(links)]
    parts += [
        f'<joint name="j{i}" type="fixed"><parent link="l0"/><child link="l{i}"/>'
        f'<origin xyz="{off[0]} {off[1]} {off[2]}"/></joint>'
        for i, (_, off, _) in enumerate(links)
        if i > 0
    ]
    path.write_text(f'<?xml version="1.0"?><robot name="{path.stem}">{"".join(parts)}</robot>')
    return path


@dataclass
class Sim:
    world: SimWorld
    camera: SimKinectCamera
    detector: GraspDetector
    background: BackgroundModel

    def spawn(self, spec: ObjectSpec, dxy: tuple[float, float], z: float) -> int:
        """``spec`` at ``dxy`` [m] from the pick bin's centre, its centre ``z`` [m] above the floor."""
        b = self.world.pick_bin
        xyz = np.array([b.center[0] + dxy[0], b.center[1] + dxy[1], b.floor_z + z])
        return self.world.spawn(spec, xyz, np.array([0.0, 0.0, 0.0, 1.0]))

    def part(self, path: Path, dxy: tuple[float, float]) -> int:
        """A URDF part at its own scale (the world scales a URDF by its base link's extents)."""
        extents = self.world.mesh_extents("urdf", str(path))
        middle = float(np.sort(extents)[1])
        spec = ObjectSpec(
            path.stem,
            "complex",
            "urdf",
            (float(extents.max()), middle, middle),
            str(path),
            (0.9, 0.1, 0.1, 1),
        )
        return self.spawn(spec, dxy, 0.017)

    def box(
        self,
        size: tuple[float, float, float],
        dxy: tuple[float, float],
        rgba: tuple[float, float, float, float],
    ) -> int:
        return self.spawn(
            ObjectSpec(f"box_{len(self.world.scene_objects)}", "box", "box", size, "", rgba),
            dxy,
            size[2] / 2 + 0.001,
        )

    def gone_after_removing(self, bodies: list[int]) -> tuple[int, Detection]:
        """Settle, detect, take ``bodies`` out of the world, detect again: objects gone."""
        self.world.settle(2.0)
        before_frame = asyncio.run(self.camera.capture())
        before = self.detector.detect(before_frame)
        for body in bodies:
            self.world.remove(body)
        after_frame = asyncio.run(self.camera.capture())
        after = self.detector.detect(after_frame)
        grasped = max(before.regions, key=lambda r: r.area).label
        height, height_after = (self.background.depth - f.depth for f in (before_frame, after_frame))
        return objects_gone(before, after, grasped, before_frame.depth.shape, height, height_after), before


@pytest.fixture(scope="module")
def sim() -> Iterator[Sim]:
    """The UR5 sim cell, connected, with its empty-bin background and a detector on it."""
    config = load_config(UR5_SIM)
    drivers = build_drivers(config)

    async def setup() -> Sim:
        for d in drivers.all():
            await d.setup()
        world, camera = drivers.world, drivers.camera
        assert isinstance(world, SimWorld) and isinstance(camera, SimKinectCamera)
        background = await _empty_bin_background(world, camera, config)
        params = config.perception.model_copy(update={"scorer": "heuristic"})
        detector = GraspDetector(params, background, config_hand(config), config.layout.pick_bin)
        return Sim(world, camera, detector, background)

    async def teardown() -> None:
        for d in reversed(drivers.all()):
            await d.shutdown()

    yield asyncio.run(setup())
    asyncio.run(teardown())


@pytest.fixture
def bin_cleared(sim: Sim) -> Iterator[Sim]:
    """``sim`` with its noise reseeded, and every object left in the world removed afterwards."""
    sim.camera.reseed(18)
    yield sim
    for o in list(sim.world.scene_objects):
        sim.world.remove(o.body_id)


@pytest.mark.parametrize(
    ("links", "dxy"),
    [(L_PROFILE, (0.0, 0.0)), (T_PROFILE, (0.06, -0.04)), (FLAT_DUMBBELL, (-0.05, 0.03))],
    ids=["l_profile", "t_profile", "flat_dumbbell"],
)
def test_a_compound_part_split_into_regions_leaves_as_one_object(
    bin_cleared: Sim, tmp_path: Path, links: list[Link], dxy: tuple[float, float]
) -> None:
    body = bin_cleared.part(write_urdf(tmp_path / "part.urdf", links), dxy)
    count, before = bin_cleared.gone_after_removing([body])
    assert len(before.regions) == len(links)  # one region per coloured link: the split at hand
    assert count == 1


def test_two_boxes_removed_together_are_two_objects_apart_or_touching(bin_cleared: Sim) -> None:
    sim = bin_cleared
    apart = [
        sim.box((0.05, 0.03, 0.04), (-0.08, 0.0), (0.9, 0.1, 0.1, 1)),
        sim.box((0.04, 0.04, 0.03), (0.06, 0.02), (0.1, 0.1, 0.9, 1)),
    ]
    count, before = sim.gone_after_removing(apart)
    assert len(before.regions) == 2 and count == 2
    # A low box against a taller one: they touch, their tops 25 mm apart in height.
    touching = [
        sim.box((0.05, 0.04, 0.05), (0.0, 0.0), (0.9, 0.1, 0.1, 1)),
        sim.box((0.04, 0.04, 0.025), (0.045, 0.0), (0.1, 0.1, 0.9, 1)),
    ]
    count, before = sim.gone_after_removing(touching)
    assert len(before.regions) == 2 and count == 2


@pytest.mark.parametrize("toppled", [False, True], ids=["slid", "slid_and_toppled"])
def test_a_neighbour_that_slid_into_the_gap_is_not_a_second_object(bin_cleared: Sim, toppled: bool) -> None:
    """The picked box leaves, and its neighbour slides into the place it left (and, toppled,
    shows another face, larger and lower): its old place is uncovered and the foreground's area
    changed, but its volume under what depth sees is still there."""
    sim = bin_cleared
    picked = sim.box((0.05, 0.04, 0.04), (-0.03, 0.0), (0.9, 0.1, 0.1, 1))
    neighbour = sim.box((0.03, 0.04, 0.05), (0.02, 0.0), (0.1, 0.1, 0.9, 1))
    sim.world.settle(2.0)
    before_frame = asyncio.run(sim.camera.capture())
    before = sim.detector.detect(before_frame)
    grasped = label_at_world(sim, before, before_frame, -0.03)
    sim.world.remove(picked)
    sim.world.remove(neighbour)
    size = (0.05, 0.04, 0.03) if toppled else (0.03, 0.04, 0.05)
    sim.box(size, (-0.025, 0.005), (0.1, 0.1, 0.9, 1))  # 45 mm into the gap
    sim.world.settle(1.0)
    after_frame = asyncio.run(sim.camera.capture())
    after = sim.detector.detect(after_frame)
    height, height_after = (sim.background.depth - f.depth for f in (before_frame, after_frame))
    assert len(before.regions) == 2
    assert objects_gone(before, after, grasped, before_frame.depth.shape, height, height_after) == 1


def label_at_world(sim: Sim, detection: Detection, frame: RGBDFrame, dx: float) -> int:
    """The label of the region nearest ``dx`` [m] along x from the pick bin's centre."""
    from perception.geometry import region_place

    x = sim.world.pick_bin.center[0] + dx
    return min(
        detection.regions,
        key=lambda r: abs(float(region_place(r, frame.T_world_camera, frame.intrinsics)[0]) - x),
    ).label
