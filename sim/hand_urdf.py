"""Writes the URDF of the simulated hand from sim/hand_spec.py (the shipped file is generated)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from sim.hand_spec import (
    FINGERS,
    HAND_MODEL_ID,
    PALM,
    THUMB_ROLL_JOINT,
    THUMB_ROLL_RANGE,
    THUMB_YAW_JOINT,
    THUMB_YAW_RANGE,
    FingerSpec,
)

PHALANX_DENSITY = 1100.0  # kg/m^3, aluminium-and-plastic phalanges
PALM_MASS = 0.45  # kg
VIRTUAL_LINK_MASS = 0.005  # kg, the thumb's yaw/roll carrier links (no geometry)
JOINT_EFFORT = 2.0  # N m
JOINT_VELOCITY = 3.0  # rad/s


def _fmt(values: tuple[float, ...] | list[float]) -> str:
    return " ".join(f"{v:.6g}" for v in values)


def _box_inertia(mass: float, size: tuple[float, float, float]) -> dict[str, str]:
    sx, sy, sz = size
    return {
        "ixx": f"{mass * (sy**2 + sz**2) / 12:.6g}",
        "iyy": f"{mass * (sx**2 + sz**2) / 12:.6g}",
        "izz": f"{mass * (sx**2 + sy**2) / 12:.6g}",
        "ixy": "0",
        "ixz": "0",
        "iyz": "0",
    }


def _add_box_link(
    robot: ET.Element,
    name: str,
    size: tuple[float, float, float],
    center: tuple[float, float, float],
    mass: float,
    rgba: str,
) -> None:
    """A link with inertial origin at the box centre: getLinkState reports the geometric centre."""
    link = ET.SubElement(robot, "link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=_fmt(center), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=f"{mass:.6g}")
    ET.SubElement(inertial, "inertia", _box_inertia(mass, size))
    for tag in ("visual", "collision"):
        element = ET.SubElement(link, tag)
        ET.SubElement(element, "origin", xyz=_fmt(center), rpy="0 0 0")
        geometry = ET.SubElement(element, "geometry")
        ET.SubElement(geometry, "box", size=_fmt(size))
        if tag == "visual":
            material = ET.SubElement(element, "material", name=f"{name}_material")
            ET.SubElement(material, "color", rgba=rgba)


def _add_virtual_link(robot: ET.Element, name: str) -> None:
    link = ET.SubElement(robot, "link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=f"{VIRTUAL_LINK_MASS}")
    ET.SubElement(
        inertial, "inertia", ixx="1e-7", iyy="1e-7", izz="1e-7", ixy="0", ixz="0", iyz="0"
    )


def _add_revolute(
    robot: ET.Element,
    name: str,
    parent: str,
    child: str,
    xyz: tuple[float, float, float],
    rpy: tuple[float, float, float],
    axis: tuple[float, float, float],
    limits: tuple[float, float],
) -> None:
    joint = ET.SubElement(robot, "joint", name=name, type="revolute")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "origin", xyz=_fmt(xyz), rpy=_fmt(rpy))
    ET.SubElement(joint, "axis", xyz=_fmt(axis))
    ET.SubElement(
        joint,
        "limit",
        lower=f"{limits[0]:.6g}",
        upper=f"{limits[1]:.6g}",
        effort=f"{JOINT_EFFORT}",
        velocity=f"{JOINT_VELOCITY}",
    )


def _add_finger(robot: ET.Element, finger: FingerSpec) -> None:
    parent = "palm"
    base_xyz = finger.base_xyz
    base_rpy = (0.0, 0.0, finger.mount_yaw)
    if finger.name == "thumb":
        _add_virtual_link(robot, "thumb_yaw_link")
        _add_revolute(
            robot,
            THUMB_YAW_JOINT,
            "palm",
            "thumb_yaw_link",
            base_xyz,
            base_rpy,
            (0.0, 0.0, 1.0),
            THUMB_YAW_RANGE,
        )
        _add_virtual_link(robot, "thumb_roll_link")
        # Axis -y: positive roll turns the thumb's curling direction towards the fingers.
        _add_revolute(
            robot,
            THUMB_ROLL_JOINT,
            "thumb_yaw_link",
            "thumb_roll_link",
            (0.0, 0.0, 0.0),
            (0.0, 0.0, 0.0),
            (0.0, -1.0, 0.0),
            THUMB_ROLL_RANGE,
        )
        parent, base_xyz, base_rpy = "thumb_roll_link", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    xyz = base_xyz
    rpy = base_rpy
    for joint_name, link_name, phalanx in zip(
        finger.flex_joint_names, finger.link_names, finger.phalanges, strict=False
    ):
        size = (phalanx.width, phalanx.length - 0.001, phalanx.thickness)
        center = (0.0, phalanx.length / 2.0, -phalanx.thickness / 2.0)
        mass = PHALANX_DENSITY * size[0] * size[1] * size[2]
        _add_box_link(robot, link_name, size, center, mass, "0.75 0.75 0.78 1")
        _add_revolute(
            robot,
            joint_name,
            parent,
            link_name,
            xyz,
            rpy,
            (1.0, 0.0, 0.0),
            (0.0, phalanx.flex_limit),
        )
        parent, xyz, rpy = link_name, (0.0, phalanx.length, 0.0), (0.0, 0.0, 0.0)


def build_hand_urdf() -> str:
    """URDF text of the hand: root link `palm`, 17 revolute joints (see sim/hand_spec.py)."""
    robot = ET.Element("robot", name=HAND_MODEL_ID)
    robot.append(ET.Comment(" Generated by sim/hand_urdf.py from sim/hand_spec.py; do not edit. "))
    _add_box_link(
        robot,
        "palm",
        (PALM.width, PALM.length, PALM.thickness),
        (0.0, 0.0, -PALM.thickness / 2.0),
        PALM_MASS,
        "0.55 0.57 0.62 1",
    )
    for finger in FINGERS:
        _add_finger(robot, finger)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def write_hand_urdf(path: Path) -> None:
    """Write the hand URDF to `path`."""
    path.write_text(build_hand_urdf())
