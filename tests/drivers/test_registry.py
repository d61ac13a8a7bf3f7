"""Drivers are found by name through entry points, including a third party's."""

from __future__ import annotations

import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import pytest

from core.errors import ConfigError
from drivers.registry import available_drivers, driver_class, parse_section
from drivers.sim import SimKinectCamera, SimWorld


def test_sim_drivers_load_by_name() -> None:
    assert driver_class("sim_world", "world", None, "world") is SimWorld
    assert driver_class("sim_kinect", "camera", None, "camera") is SimKinectCamera


def test_parse_section_validates_params() -> None:
    name, params = parse_section(
        {"driver": "sim_kinect", "pose": {"xyz": [0, 0, 1]}}, "camera", "x.yaml", "camera"
    )
    assert name == "sim_kinect"
    assert params.width == 640  # type: ignore[attr-defined]


def test_section_without_driver_key() -> None:
    with pytest.raises(ConfigError) as info:
        parse_section({"pose": {"xyz": [0, 0, 1]}}, "camera", "x.yaml", "camera")
    assert info.value.key == "camera.driver"


@pytest.fixture
def third_party(tmp_path: Path) -> Iterator[str]:
    """An installed-looking distribution on sys.path that registers its own camera driver."""
    module = tmp_path / "acme_camera.py"
    module.write_text(
        textwrap.dedent(
            """
            from drivers.base import Camera
            from core.params import StrictParams

            class AcmeParams(StrictParams):
                serial: str

            class AcmeCamera(Camera):
                Params = AcmeParams

                @classmethod
                def from_params(cls, name, params, context):
                    return cls(name)

                async def _connect(self): ...
                async def _disconnect(self): ...
                async def _capture(self): raise NotImplementedError
            """
        )
    )
    dist = tmp_path / "acme_camera-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: acme-camera\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[pickcell.drivers]\nacme = acme_camera:AcmeCamera\n")
    sys.path.insert(0, str(tmp_path))
    try:
        yield "acme"
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("acme_camera", None)


def test_third_party_entry_point_is_found(third_party: str) -> None:
    assert third_party in available_drivers()
    name, params = parse_section({"driver": "acme", "serial": "A1"}, "camera", "x.yaml", "camera")
    assert name == "acme"
    assert params.serial == "A1"  # type: ignore[attr-defined]
    with pytest.raises(ConfigError) as info:
        parse_section({"driver": "acme", "serail": "A1"}, "camera", "x.yaml", "camera")
    assert info.value.key == "camera.serail"
