"""Suite files: every mistake names the suite file and key; user objects spawn from the file."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from cell.hardware import build_drivers, connected
from cell.lab.scenario_suite import GraspMethod, load_suite
from core.errors import ConfigError
from drivers.sim import SimKinectCamera, SimWorld, generate_scene
from tests.conftest import REPO

SUITES = REPO / "configs" / "scenarios"
CUBE_OBJ = """v -0.5 -0.5 -0.5
v 0.5 -0.5 -0.5
v 0.5 0.5 -0.5
v -0.5 0.5 -0.5
v -0.5 -0.5 0.5
v 0.5 -0.5 0.5
v 0.5 0.5 0.5
v -0.5 0.5 0.5
f 1 3 2
f 1 4 3
f 5 6 7
f 5 7 8
f 1 2 6
f 1 6 5
f 2 3 7
f 2 7 6
f 3 4 8
f 3 8 7
f 4 1 5
f 4 5 8
"""


def write_suite(folder: Path, body: dict) -> Path:
    robots = {r: str(REPO / "configs" / f"{r}_sim.yaml") for r in ("ur5", "baxter", "yumi")}
    path = folder / "suite.yaml"
    path.write_text(yaml.safe_dump({"name": "t", "robots": robots, **body}), encoding="utf-8")
    return path


@pytest.mark.parametrize("name", ["single", "clutter8", "boxes40"])
def test_shipped_suites_load_for_every_robot(name: str) -> None:
    suite = load_suite(SUITES / f"{name}.yaml")
    assert suite.paper is not None and suite.paper.success_rate is not None
    assert len(suite.seeds) >= 17
    for robot in ("ur5", "baxter", "yumi"):
        config = suite.config_for(robot)
        assert not config.bus.enabled
        assert config.drivers["camera"].params.noise.enabled  # type: ignore[attr-defined]
    if name == "boxes40":  # YuMi's smaller bin takes fewer, smaller boxes (robot_scene)
        scene = suite.config_for("yumi").drivers["world"].params.scene  # type: ignore[attr-defined]
        assert scene.objects == 24 and suite.config_for("ur5").drivers["world"].params.scene.objects == 40  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    ("body", "key", "reason"),
    [
        ({"scene": {"kind": "heap"}}, "scene.kind", "single"),
        ({"scene": {"objcts": 8}}, "scene.objcts", "did you mean 'objects'"),
        ({"object_set": [{"kind": "box", "size_m": [0.2, 0.1]}]}, "object_set[0]", "min <= max"),
        ({"object_set": [{"kind": "pybullet_data", "names": ["nope/*.urdf"]}]}, "object_set[0]", "nope"),
        ({"object_set": [{"kind": "mesh", "path": "missing.obj"}]}, "object_set[0]", "not found"),
        ({"camera": {"noise": {"dropout_rate": 2.0}}}, "camera.noise.dropout_rate", "less than"),
        ({"seeds": []}, "seeds", "no seeds"),
    ],
)
def test_a_bad_suite_names_the_file_the_key_and_the_reason(
    tmp_path: Path, body: dict, key: str, reason: str
) -> None:
    path = write_suite(tmp_path, body)
    with pytest.raises(ConfigError) as info:
        load_suite(path)
    message = str(info.value)
    assert str(path) in message and key in message and reason in message, message


def test_an_unknown_robot_is_a_config_error(tmp_path: Path) -> None:
    suite = load_suite(write_suite(tmp_path, {}))
    with pytest.raises(ConfigError, match="no robot 'kuka'"):
        suite.config_for("kuka")


def test_a_users_own_mesh_and_urdf_spawn_at_their_declared_size(tmp_path: Path) -> None:
    (tmp_path / "objects").mkdir()
    (tmp_path / "objects" / "cube.obj").write_text(CUBE_OBJ, encoding="utf-8")
    (tmp_path / "objects" / "cube.urdf").write_text(
        """<robot name="cube"><link name="base">
  <inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>
  <visual><geometry><mesh filename="cube.obj"/></geometry></visual>
  <collision><geometry><mesh filename="cube.obj"/></geometry></collision>
</link></robot>""",
        encoding="utf-8",
    )
    path = write_suite(
        tmp_path,
        {
            "scene": {"kind": "pile", "objects": 4},
            "object_set": [
                {"kind": "mesh", "path": "objects/cube.obj", "size_m": [0.05, 0.05]},
                {"kind": "urdf", "path": "objects/cube.urdf", "size_m": [0.04, 0.04]},
            ],
        },
    )
    config = load_suite(path).config_for("ur5")
    drivers = build_drivers(config)

    async def run() -> tuple[list[str], list[float], int]:
        async with connected(drivers):
            world, camera = drivers.world, drivers.camera
            assert isinstance(world, SimWorld) and isinstance(camera, SimKinectCamera)
            record = generate_scene(world, 7)
            truth = world.ground_truth().objects()
            await camera.capture()
            seg = camera.last_segmentation
            assert seg is not None
            visible = sum(1 for o in world.scene_objects if (seg == o.body_id).any())
            extents = [float(np.max(t.aabb_max - t.aabb_min)) for t in truth]
            return [s.shape for s in record.objects], extents, visible

    shapes, extents, visible = asyncio.run(run())
    assert set(shapes) <= {"mesh", "urdf"} and len(shapes) == 4
    # A cube of edge s has a longest extent s (axis-aligned) to s * sqrt(3) (any rotation).
    assert all(0.035 < e < 0.05 * np.sqrt(3) + 0.01 for e in extents), extents
    assert visible >= 3


def test_a_grasp_method_replaces_the_configs_scorer_and_detector() -> None:
    suite = load_suite(SUITES / "single.yaml")
    own = suite.config_for("ur5").perception
    assert own.detector == "analytic"
    config = suite.config_for("ur5", GraspMethod(scorer="heuristic", detector="grpn"))
    assert (config.perception.scorer, config.perception.detector) == ("heuristic", "grpn")
    assert suite.config_for("ur5", GraspMethod(detector="regression")).perception.scorer == own.scorer
    assert GraspMethod(scorer="cnn", detector="grpn").suffix() == "-grpn-cnn"
    assert GraspMethod().suffix() == "" and GraspMethod().overrides() == {}
    with pytest.raises(ConfigError, match="perception"):
        suite.config_for("ur5", GraspMethod(detector="yolo"))


def test_a_resumed_run_must_ask_for_the_detector_it_ran_with(tmp_path: Path) -> None:
    from cell.lab.scenario_runner import RUN_MANIFEST, check_manifest

    asked = {"suite": "single", "robots": ["ur5"], "seeds": [1], "scorer": None, "detector": None}
    (tmp_path / RUN_MANIFEST).write_text(json.dumps({**asked, "detector": "grpn"}))
    with pytest.raises(ConfigError, match="detector"):
        check_manifest(tmp_path, asked)
    check_manifest(tmp_path, {**asked, "detector": "grpn"})
    # A run from before the detector seam has no such key: it ran with the configs' detector.
    (tmp_path / RUN_MANIFEST).write_text(json.dumps({k: v for k, v in asked.items() if k != "detector"}))
    check_manifest(tmp_path, asked)
