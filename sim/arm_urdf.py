"""Writes the URDF of the SDA5F's right arm (S, L, E, U, R, B, T) from sim/arm_chain.py.

The root link is `torso_link_b1` (the arm base frame; the torso axis is held at the cell's
angle outside this model), then the seven revolute joints with the ros-industrial origins and
axes, then the fixed `tool0`. Each link's geometry is one cylinder from its joint to the next
joint (rough radii, for collision and display); the torso column is a cylinder on the torso
axis from the floor to the shoulders. Limits and velocities come from sim/arm_limits.py.

Regenerate the shipped file with `python -m sim.arm_urdf` (a test checks it is up to date).
"""

from __future__ import annotations

import argparse
import logging
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from sim.arm_chain import (
    ARM_JOINT_NAMES,
    ARM_LINKS,
    ARM_ROOT_LINK,
    TOOL0_LINK,
    TOOL0_RPY,
    TOOL0_XYZ,
    TORSO_JOINT_XYZ,
    TORSO_RADIUS,
    ArmLinkSpec,
)
from sim.arm_limits import SDA5F_LIMITS
from sim.errors import ArmModelError
from sim.hand_spec import PALM
from sim.transforms import Matrix4, se3

logger = logging.getLogger(__name__)

ARM_MODEL_ID = "sda5f-right-arm-v2"
JOINT_EFFORT = 50.0  # N m, nominal (the simulation is kinematic)
TORSO_TOP = 0.25  # m above the torso link origin: the top of the torso column
TOOL0_RADIUS = 0.03  # m
TOOL0_THICKNESS = 0.008  # m, a disc on the arm side of tool0 (z in [-t, 0])

TOOL0_HAND_GAP = 0.01  # m, an adapter plate between the tool face and the wrist of the hand


def tool0_T_palm() -> Matrix4:
    """Default pose (4x4) of the hand's palm frame (docs/conventions.md) in tool0.

    The fingers point out of the tool face (palm +y = tool0 +z), the palm faces tool0 +x
    (palm +z = tool0 +x) and the thumb tool0 +y. The wrist edge of the palm (palm y =
    -length/2) sits `TOOL0_HAND_GAP` m beyond the tool face, and the palm's thickness (behind
    its palmar face) is centred on the tool axis. A cell file may give its own mounting.
    """
    rotation = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return se3(rotation, [PALM.thickness / 2.0, 0.0, TOOL0_HAND_GAP + PALM.length / 2.0])


def _fmt(values: Iterable[float]) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def _cylinder_inertia(mass: float, radius: float, length: float) -> dict[str, str]:
    side = mass * (3.0 * radius**2 + length**2) / 12.0
    return {
        "ixx": f"{side:.6g}",
        "iyy": f"{side:.6g}",
        "izz": f"{mass * radius**2 / 2.0:.6g}",
        "ixy": "0",
        "ixz": "0",
        "iyz": "0",
    }


def _segment_origin(start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(centre, rpy, length) of a cylinder (along its z) from `start` to `end` (m)."""
    direction = end - start
    length = float(np.linalg.norm(direction))
    rotation, _ = Rotation.align_vectors([direction / length], [[0.0, 0.0, 1.0]])
    return (start + end) / 2.0, rotation.as_euler("xyz"), length


def _add_cylinder_link(
    robot: ET.Element,
    name: str,
    radius: float,
    start: tuple[float, float, float],
    end: tuple[float, float, float],
    mass: float,
    rgba: str,
) -> None:
    center, rpy, length = _segment_origin(np.asarray(start, float), np.asarray(end, float))
    link = ET.SubElement(robot, "link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=_fmt(center), rpy=_fmt(rpy))
    ET.SubElement(inertial, "mass", value=f"{mass:.6g}")
    ET.SubElement(inertial, "inertia", _cylinder_inertia(mass, radius, length))
    for tag in ("visual", "collision"):
        element = ET.SubElement(link, tag)
        ET.SubElement(element, "origin", xyz=_fmt(center), rpy=_fmt(rpy))
        geometry = ET.SubElement(element, "geometry")
        ET.SubElement(geometry, "cylinder", radius=f"{radius:.6g}", length=f"{length:.6g}")
        if tag == "visual":
            material = ET.SubElement(element, "material", name=f"{name}_material")
            ET.SubElement(material, "color", rgba=rgba)


def _add_joint(
    robot: ET.Element,
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: Iterable[float],
    rpy: Iterable[float],
) -> ET.Element:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "origin", xyz=_fmt(xyz), rpy=_fmt(rpy))
    return joint


def _next_origin(index: int) -> tuple[float, float, float]:
    """Where link `index`'s cylinder ends: the next joint's origin (or tool0) in its frame."""
    return ARM_LINKS[index + 1].xyz if index + 1 < len(ARM_LINKS) else TOOL0_XYZ


def build_arm_urdf() -> str:
    """URDF text: root `torso_link_b1`, 7 revolute joints (S..T), fixed `tool0`."""
    limits = SDA5F_LIMITS
    if limits.joint_count != len(ARM_LINKS):
        raise ArmModelError(f"{limits.joint_count} joint limits for {len(ARM_LINKS)} arm links")
    robot = ET.Element("robot", name=ARM_MODEL_ID)
    robot.append(
        ET.Comment(
            " Generated by sim/arm_urdf.py from sim/arm_chain.py and "
            "sim/arm_limits.py; do not edit. "
        )
    )
    floor = (0.0, 0.0, -TORSO_JOINT_XYZ[2])
    _add_cylinder_link(
        robot, ARM_ROOT_LINK, TORSO_RADIUS, floor, (0.0, 0.0, TORSO_TOP), 40.0, "0.2 0.2 0.22 1"
    )
    parent = ARM_ROOT_LINK
    colours = ("0.1 0.3 0.7 1", "0.8 0.8 0.82 1")  # Yaskawa blue and silver, alternating
    for i, link in enumerate(ARM_LINKS):
        _add_link(robot, i, link, colours[i % 2])
        joint = _add_joint(
            robot, link.joint_name, "revolute", parent, link.link_name, link.xyz, link.rpy
        )
        ET.SubElement(joint, "axis", xyz=_fmt(link.axis))
        ET.SubElement(
            joint,
            "limit",
            lower=f"{limits.lower[i]:.9g}",
            upper=f"{limits.upper[i]:.9g}",
            effort=f"{JOINT_EFFORT:g}",
            velocity=f"{limits.velocity[i]:.9g}",
        )
        parent = link.link_name
    _add_cylinder_link(
        robot,
        TOOL0_LINK,
        TOOL0_RADIUS,
        (0.0, 0.0, -TOOL0_THICKNESS),
        (0.0, 0.0, 0.0),
        0.05,
        "0.3 0.3 0.3 1",
    )
    _add_joint(robot, "joint_tool0", "fixed", parent, TOOL0_LINK, TOOL0_XYZ, TOOL0_RPY)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def _add_link(robot: ET.Element, index: int, link: ArmLinkSpec, rgba: str) -> None:
    _add_cylinder_link(
        robot, link.link_name, link.radius, (0.0, 0.0, 0.0), _next_origin(index), link.mass, rgba
    )


def default_arm_urdf_path() -> Path:
    """Where the shipped arm URDF lives (assets/arm/sda5f.urdf), whether or not it exists yet."""
    import assets

    return Path(assets.__file__).resolve().parent / "arm" / "sda5f.urdf"


def write_arm_urdf(path: Path) -> None:
    """Write the arm URDF to `path` (parent directories created)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(build_arm_urdf())


def main(argv: list[str] | None = None) -> int:
    """Regenerate the shipped arm URDF (or write it to --out)."""
    parser = argparse.ArgumentParser(prog="python -m sim.arm_urdf", description=__doc__)
    parser.add_argument("--out", type=Path, default=default_arm_urdf_path(), help="output path")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    write_arm_urdf(args.out)
    logger.info("wrote %s (%d joints)", args.out, len(ARM_LINKS))
    return 0


__all__ = [
    "ARM_JOINT_NAMES",
    "ARM_MODEL_ID",
    "build_arm_urdf",
    "default_arm_urdf_path",
    "tool0_T_palm",
    "write_arm_urdf",
]


if __name__ == "__main__":
    raise SystemExit(main())
