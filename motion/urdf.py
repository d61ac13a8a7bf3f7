"""Compose a robot's URDF with its gripper model into one file PyBullet and Pinocchio both load.

The robot's own URDF is read as XML; ``package://`` mesh URIs become absolute paths, links and
joints of a gripper we replace are stripped, and the palm-and-two-fingers gripper is attached at
the flange. The result is written once per content hash under the user's cache folder.
"""

from __future__ import annotations

import hashlib
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import numpy.typing as npt

from core import ArmModel
from core.gripper import FINGER_LEFT, FINGER_RIGHT, PALM, GripperSpec
from motion.errors import MotionError
from motion.robots import RobotSpec

TCP_FRAME = "gripper_tcp"
PALM_LINK = PALM
FINGER_JOINTS = ("gripper_finger_left_joint", "gripper_finger_right_joint")
FINGER_LINKS = (FINGER_LEFT, FINGER_RIGHT)


def cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "pickcell" / "urdf"


def _box_link(
    name: str, size: tuple[float, float, float], xyz: tuple[float, float, float], mass: float, rgba: str
) -> ET.Element:
    link = ET.Element("link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0")
    ET.SubElement(inertial, "mass", value=f"{mass}")
    ET.SubElement(inertial, "inertia", ixx="1e-4", ixy="0", ixz="0", iyy="1e-4", iyz="0", izz="1e-4")
    for tag in ("visual", "collision"):
        part = ET.SubElement(link, tag)
        ET.SubElement(part, "origin", xyz=" ".join(f"{v:.5f}" for v in xyz), rpy="0 0 0")
        geometry = ET.SubElement(part, "geometry")
        ET.SubElement(geometry, "box", size=" ".join(f"{v:.5f}" for v in size))
        if tag == "visual":
            material = ET.SubElement(part, "material", name=f"{name}_material")
            ET.SubElement(material, "color", rgba=rgba)
    return link


def _joint(
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: tuple[float, float, float],
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> ET.Element:
    joint = ET.Element("joint", name=name, type=kind)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(
        joint, "origin", xyz=" ".join(f"{v:.6f}" for v in xyz), rpy=" ".join(f"{v:.6f}" for v in rpy)
    )
    return joint


def gripper_elements(flange: str, flange_rpy: tuple[float, float, float], g: GripperSpec) -> list[ET.Element]:
    """Palm, two prismatic fingers (opening along the palm's x) and the TCP frame."""
    px, py, pz = g.palm_size_m
    fx, fy, fz = g.finger_size_m
    out = [
        _joint("gripper_mount", "fixed", flange, PALM_LINK, (0.0, 0.0, 0.0), flange_rpy),
        _box_link(PALM_LINK, (px, py, pz), (0.0, 0.0, pz / 2), 0.3, "0.2 0.2 0.2 1"),
    ]
    for joint, link, sign in zip(FINGER_JOINTS, FINGER_LINKS, (-1.0, 1.0), strict=True):
        j = _joint(joint, "prismatic", PALM_LINK, link, (sign * g.closed_width_m / 2, 0.0, pz))
        ET.SubElement(j, "axis", xyz=f"{sign:.0f} 0 0")
        ET.SubElement(
            j,
            "limit",
            lower="0",
            upper=f"{g.stroke_m / 2:.6f}",
            effort=f"{g.max_force_n:.1f}",
            velocity=f"{g.speed_m_s:.3f}",
        )
        out += [j, _box_link(link, (fx, fy, fz), (sign * fx / 2, 0.0, fz / 2), 0.05, "0.1 0.1 0.1 1")]
    tcp = ET.Element("link", name=TCP_FRAME)
    out += [_joint("gripper_tcp_joint", "fixed", PALM_LINK, TCP_FRAME, (0.0, 0.0, g.tcp_offset_m)), tcp]
    return out


def compose_urdf(spec: RobotSpec) -> Path:
    """The robot + gripper URDF for ``spec`` (written to the cache on first use).

    Raises:
        MotionError: The robot URDF is missing, unreadable, or lacks the flange link.
    """
    if not spec.urdf.is_file():
        raise MotionError(f"{spec.name}: URDF not found at {spec.urdf}")
    try:
        tree = ET.parse(spec.urdf)
    except ET.ParseError as exc:
        raise MotionError(f"{spec.name}: cannot parse {spec.urdf}: {exc}") from None
    robot = tree.getroot()
    for element in list(robot):
        name = element.get("name", "")
        if element.tag in ("transmission", "gazebo") or (
            element.tag in ("link", "joint") and name.startswith(spec.strip_prefixes) and spec.strip_prefixes
        ):
            robot.remove(element)
    if not any(e.tag == "link" and e.get("name") == spec.flange for e in robot):
        raise MotionError(f"{spec.name}: flange link {spec.flange!r} not in {spec.urdf}")
    for mesh in robot.iter("mesh"):
        uri = mesh.get("filename", "")
        if uri.startswith("package://"):
            mesh.set("filename", str(spec.package_root / uri.removeprefix("package://")))
        elif uri and not os.path.isabs(uri):
            mesh.set("filename", str(spec.urdf.parent / uri))
    robot.extend(gripper_elements(spec.flange, spec.flange_rpy, spec.gripper))
    for link in robot.iter("link"):
        if link.find("inertial") is None:  # PyBullet warns on stdout about each massless link
            inertial = ET.SubElement(link, "inertial")
            ET.SubElement(inertial, "mass", value="0.001")
            ET.SubElement(inertial, "inertia", ixx="1e-8", ixy="0", ixz="0", iyy="1e-8", iyz="0", izz="1e-8")
    text = ET.tostring(robot, encoding="unicode")
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    out = cache_dir() / f"{spec.name}-{digest}.urdf"
    if not out.is_file():
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text('<?xml version="1.0"?>\n' + text, encoding="utf-8")
        tmp.replace(out)  # atomic: parallel scenario workers may race here
    return out


def arm_model(spec: RobotSpec, T_world_base: npt.NDArray[np.float64]) -> ArmModel:
    """The :class:`ArmModel` every arm driver of ``spec`` reports: composed URDF, joints, TCP."""
    return ArmModel(str(compose_urdf(spec)), spec.arm_joints, TCP_FRAME, spec.limits, T_world_base, spec.name)


def compose_hand_urdf(g: GripperSpec) -> Path:
    """The gripper alone, on a small base link: a free-floating hand for grasp trials in sim."""
    robot = ET.Element("robot", name="pickcell_hand")
    robot.append(_box_link("hand_base", (0.02, 0.02, 0.02), (0.0, 0.0, -0.01), 0.2, "0.3 0.3 0.3 1"))
    for element in gripper_elements("hand_base", (0.0, 0.0, 0.0), g):
        if element.tag == "link" and element.get("name") == TCP_FRAME:  # massless frame: a tiny inertia
            inertial = ET.SubElement(element, "inertial")
            ET.SubElement(inertial, "mass", value="0.001")
            ET.SubElement(inertial, "inertia", ixx="1e-7", ixy="0", ixz="0", iyy="1e-7", iyz="0", izz="1e-7")
        robot.append(element)
    text = ET.tostring(robot, encoding="unicode")
    path = cache_dir() / f"hand-{hashlib.sha256(text.encode()).hexdigest()[:16]}.urdf"
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return path
