"""Every drawn object is one the robot's gripper can hold: its graspable width lies between the
closed fingers plus the squeeze and the open fingers less their margin, on every robot."""

from __future__ import annotations

import asyncio
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from cell.config import load_config
from cell.lab.scenario_suite import load_suite
from core.errors import ConfigError, DriverError
from drivers.sim import ObjectSpec, SimWorld, generate_scene
from drivers.sim.object_set import draw_object
from drivers.sim.objects import (
    MEASURE_SLACK_M,
    SQUEEZE_M,
    holdable_widths,
    mesh_scale,
    sample_object,
)
from drivers.sim.world import SceneParams, SimWorldParams
from motion.robots import robot_spec
from perception.validation import MIN_SQUEEZE_M
from tests.conftest import REPO

ROBOTS = ("ur5", "baxter", "yumi")
SUITES = REPO / "configs" / "scenarios"


@pytest.fixture(scope="module")
def world() -> Iterator[SimWorld]:
    """A connected world: it measures the meshes' extents."""
    w = SimWorld("world", SimWorldParams())
    asyncio.run(w.setup())
    yield w
    asyncio.run(w.shutdown())


def graspable(world: SimWorld, spec: ObjectSpec) -> tuple[float, float]:
    """(narrowest, widest) horizontal width [m] the gripper closes across over the object's
    resting poses (a mesh: its middle extent as spawned)."""
    if spec.shape == "box":
        _, short, height = spec.size
        return short, max(short, height)  # flat on its largest face: across the wider of the two
    if spec.shape in ("cylinder", "sphere"):
        return 2 * spec.size[0], 2 * spec.size[0]
    extents = world.mesh_extents(spec.shape, spec.asset)
    middle = float(np.sort(extents)[1]) * mesh_scale(extents, spec.size)
    return middle, middle


def test_the_bounds_come_from_each_robots_gripper() -> None:
    assert SQUEEZE_M == MIN_SQUEEZE_M  # the squeeze perception's validation asks for
    for robot in ROBOTS:
        g = robot_spec(robot).gripper
        lo, hi = holdable_widths(g)
        assert lo == pytest.approx(g.closed_width_m + SQUEEZE_M + MEASURE_SLACK_M)
        assert g.closed_width_m < lo < hi < g.max_width_m
        config = load_config(REPO / "configs" / f"{robot}_sim.yaml")
        assert config.drivers["world"].params.scene.grasp_width_m == (lo, hi)  # type: ignore[attr-defined]
    # The UR5's widest object is what it drew before the bounds were derived (0.85 x 75 mm), so
    # its scenes stay as they were but where the new narrowest bites.
    assert holdable_widths(robot_spec("ur5").gripper)[1] == 0.85 * 0.075
    assert holdable_widths(robot_spec("baxter").gripper)[0] == pytest.approx(0.030)


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("source", ["clutter8", "single", "config"])
def test_every_drawn_object_lies_within_the_robots_widths(world: SimWorld, robot: str, source: str) -> None:
    if source == "config":
        scene = load_config(REPO / "configs" / f"{robot}_sim.yaml").drivers["world"].params.scene  # type: ignore[attr-defined]
    else:
        scene = load_suite(SUITES / f"{source}.yaml").config_for(robot).drivers["world"].params.scene  # type: ignore[attr-defined]
    assert isinstance(scene, SceneParams) and scene.grasp_width_m is not None
    lo, hi = scene.grasp_width_m
    size_hi = max(e.size_m[1] for e in scene.object_set) if scene.object_set else scene.size_range[1]
    kinds = set()
    for seed in range(150):
        rng = np.random.default_rng(seed)
        if scene.object_set:
            spec = draw_object(rng, scene.object_set, 0, (lo, hi), world.mesh_extents)
        else:
            cls = scene.classes[seed % len(scene.classes)]
            spec = sample_object(rng, cls, 0, (lo, hi), scene.size_range, world.mesh_extents)
        narrow, wide = graspable(world, spec)
        assert lo - 1e-12 <= narrow <= wide <= hi + 1e-12, (seed, spec)
        if spec.shape in ("urdf", "mesh"):  # grown to the narrowest width, still within its size
            extents = world.mesh_extents(spec.shape, spec.asset)
            assert float(extents.max()) * mesh_scale(extents, spec.size) <= size_hi + 1e-12, (seed, spec)
        kinds.add(spec.shape)
    assert kinds >= {"box", "cylinder", "urdf"}


def test_the_same_seed_draws_the_same_objects(world: SimWorld) -> None:
    scene = load_suite(SUITES / "clutter8.yaml").config_for("baxter").drivers["world"].params.scene  # type: ignore[attr-defined]
    draws = [
        [
            draw_object(
                np.random.default_rng(3), scene.object_set, i, scene.grasp_width_m, world.mesh_extents
            )
            for i in range(8)
        ]
        for _ in range(2)
    ]
    assert draws[0] == draws[1]


def yumi_variant(tmp_path: Path, scene: str) -> Path:
    text = (REPO / "configs" / "yumi_sim.yaml").read_text()
    anchor = "    kind: pile                      # single | pile | packed\n"
    assert anchor in text
    path = tmp_path / "cell.yaml"
    path.write_text(text.replace(anchor, anchor + scene))
    return path


def test_a_config_may_narrow_the_widths_but_not_ask_for_objects_the_gripper_cannot_hold(
    tmp_path: Path,
) -> None:
    narrower = load_config(yumi_variant(tmp_path, "    grasp_width_m: [0.04, 0.05]\n"))
    assert narrower.drivers["world"].params.scene.grasp_width_m == (0.04, 0.05)  # type: ignore[attr-defined]
    with pytest.raises(ConfigError) as info:
        load_config(yumi_variant(tmp_path, "    grasp_width_m: [0.025, 0.05]\n"))
    assert info.value.key == "world.scene.grasp_width_m"
    assert "holds objects 30.0-51.0 mm across" in str(info.value) and "yumi" in str(info.value)


def test_a_world_without_a_robot_draws_nothing_it_cannot_size() -> None:
    world = SimWorld("world", SimWorldParams())
    world.connect()
    with pytest.raises(DriverError, match="grasp widths"):
        generate_scene(world, 0)
