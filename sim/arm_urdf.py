"""Writes the URDF of one simulated SDA5F arm (S, L, E, U, R, B, T) from its enforced limits.

The kinematics are an in-line roll-pitch chain approximating one arm of the YASKAWA Motoman
SDA5F; see assets/arm/README.md for the sources and what is simplified.

Arm base frame (`base_link`, z up): origin at the centre of the S joint's mounting face,
+z along the S axis (up), +x forward, +y to the left. In the zero pose the arm stands straight
up along +z; the roll joints S, E, R, T turn about their link's +z (the arm axis) and the pitch
joints L, U, B about +y, so a positive pitch tilts what follows towards +x. The `flange` frame
sits on the tool end of link T: +z out of the tool face, x and y those of link T.

Regenerate the shipped file with `python -m sim.arm_urdf` (a test checks it is up to date).
"""

from __future__ import annotations

import argparse
import logging
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drivers.arm.sda5f_limits import SDA5F_JOINT_NAMES, SDA5F_LIMITS
from mapping.frames import Matrix4, se3
from sim.hand_spec import PALM

logger = logging.getLogger(__name__)

ARM_MODEL_ID = "sda5f-arm-sim-v1"
BASE_LINK = "base_link"
FLANGE_LINK = "flange"
JOINT_EFFORT = 50.0  # N m, nominal (the simulation is kinematic)

_ROLL = (0.0, 0.0, 1.0)
_PITCH = (0.0, 1.0, 0.0)


@dataclass(frozen=True)
class ArmLinkSpec:
    """One moving link: a cylinder of `length` x `radius` (m) from its joint along +z, `mass` kg.

    `axis` is the axis of the joint that drives the link, in the link frame (= parent frame
    at zero angle).
    """

    joint_name: str
    link_name: str
    axis: tuple[float, float, float]
    length: float
    radius: float
    mass: float


# Segment lengths (m) between successive joint origins, rounded from the joint origins of
# ros-industrial motoman_sda5f_support/urdf/arm_macro.xacro (their along-arm components; the
# lateral offsets of a few cm are dropped). Radii and masses are rough guesses for collision
# and visualisation only.
_SEGMENTS: tuple[tuple[tuple[float, float, float], float, float, float], ...] = (
    (_ROLL, 0.142, 0.060, 4.0),  # S -> L
    (_PITCH, 0.165, 0.055, 3.5),  # L -> E
    (_ROLL, 0.105, 0.050, 3.0),  # E -> U
    (_PITCH, 0.134, 0.045, 2.5),  # U -> R
    (_ROLL, 0.136, 0.040, 2.0),  # R -> B
    (_PITCH, 0.148, 0.035, 1.5),  # B -> T
    (_ROLL, 0.050, 0.030, 0.5),  # T -> flange
)

ARM_LINKS: tuple[ArmLinkSpec, ...] = tuple(
    ArmLinkSpec(f"joint_{i}_{name.lower()}", f"link_{i}_{name.lower()}", axis, length, radius, mass)
    for i, (name, (axis, length, radius, mass)) in enumerate(
        zip(SDA5F_JOINT_NAMES, _SEGMENTS, strict=True), start=1
    )
)
ARM_JOINT_NAMES: tuple[str, ...] = tuple(link.joint_name for link in ARM_LINKS)
BASE_RADIUS = 0.07  # m, the mounting pedestal below the S joint
BASE_HEIGHT = 0.04  # m
FLANGE_RADIUS = 0.03  # m
FLANGE_THICKNESS = 0.008  # m, a disc on the tool side of the flange frame (z in [-t, 0])

FLANGE_HAND_GAP = 0.01  # m, an adapter plate between the tool face and the wrist of the hand


def flange_T_palm() -> Matrix4:
    """Pose (4x4) of the hand's palm frame (docs/conventions.md) in the flange frame.

    The fingers point out of the tool face (palm +y = flange +z), the palm faces flange +x
    (palm +z = flange +x) and the thumb flange +y. The wrist edge of the palm (palm y =
    -length/2) sits `FLANGE_HAND_GAP` m beyond the tool face, and the palm's thickness (behind
    its palmar face) is centred on the flange axis.
    """
    rotation = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return se3(rotation, [PALM.thickness / 2.0, 0.0, FLANGE_HAND_GAP + PALM.length / 2.0])


def zero_pose_flange_height() -> float:
    """Height (m) of the flange frame above the base frame with every joint at 0."""
    return sum(link.length for link in ARM_LINKS)


def _fmt(values: tuple[float, ...]) -> str:
    return " ".join(f"{v:.6g}" for v in values)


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


def _add_cylinder_link(
    robot: ET.Element,
    name: str,
    radius: float,
    length: float,
    z_center: float,
    mass: float,
    rgba: str,
) -> None:
    link = ET.SubElement(robot, "link", name=name)
    center = _fmt((0.0, 0.0, z_center))
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=center, rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=f"{mass:.6g}")
    ET.SubElement(inertial, "inertia", **_cylinder_inertia(mass, radius, length))
    for tag in ("visual", "collision"):
        element = ET.SubElement(link, tag)
        ET.SubElement(element, "origin", xyz=center, rpy="0 0 0")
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
    z_offset: float,
) -> ET.Element:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "origin", xyz=_fmt((0.0, 0.0, z_offset)), rpy="0 0 0")
    return joint


def build_arm_urdf() -> str:
    """URDF text of the arm: root `base_link`, 7 revolute joints (S..T), fixed `flange`."""
    limits = SDA5F_LIMITS
    if limits.joint_count != len(ARM_LINKS):
        raise ValueError(f"{limits.joint_count} joint limits for {len(ARM_LINKS)} arm links")
    robot = ET.Element("robot", name=ARM_MODEL_ID)
    robot.append(
        ET.Comment(" Generated by sim/arm_urdf.py from drivers/arm/sda5f_limits.py; do not edit. ")
    )
    _add_cylinder_link(
        robot, BASE_LINK, BASE_RADIUS, BASE_HEIGHT, -BASE_HEIGHT / 2.0, 5.0, "0.2 0.2 0.22 1"
    )
    parent, offset = BASE_LINK, 0.0
    colours = ("0.1 0.3 0.7 1", "0.8 0.8 0.82 1")  # Yaskawa blue and silver, alternating
    for i, link in enumerate(ARM_LINKS):
        _add_cylinder_link(
            robot,
            link.link_name,
            link.radius,
            link.length,
            link.length / 2.0,
            link.mass,
            colours[i % 2],
        )
        joint = _add_joint(robot, link.joint_name, "revolute", parent, link.link_name, offset)
        ET.SubElement(joint, "axis", xyz=_fmt(link.axis))
        ET.SubElement(
            joint,
            "limit",
            lower=f"{limits.lower[i]:.9g}",
            upper=f"{limits.upper[i]:.9g}",
            effort=f"{JOINT_EFFORT:g}",
            velocity=f"{limits.velocity[i]:.9g}",
        )
        parent, offset = link.link_name, link.length
    _add_cylinder_link(
        robot,
        FLANGE_LINK,
        FLANGE_RADIUS,
        FLANGE_THICKNESS,
        -FLANGE_THICKNESS / 2.0,
        0.05,
        "0.3 0.3 0.3 1",
    )
    _add_joint(robot, "joint_flange", "fixed", parent, FLANGE_LINK, offset)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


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
    logger.info(
        "wrote %s (%d joints, flange %.3f m above the base at zero)",
        args.out,
        len(ARM_LINKS),
        zero_pose_flange_height(),
    )
    return 0


__all__ = [
    "ARM_JOINT_NAMES",
    "ARM_LINKS",
    "ARM_MODEL_ID",
    "BASE_LINK",
    "FLANGE_LINK",
    "ArmLinkSpec",
    "build_arm_urdf",
    "default_arm_urdf_path",
    "flange_T_palm",
    "write_arm_urdf",
    "zero_pose_flange_height",
]


if __name__ == "__main__":
    raise SystemExit(main())
