"""The robot cell: where the robot and the appliance stand, the torso angle, the hand mounting.

Frames (docs/conventions.md): the cell world (z up, on the floor) is the vis world. The robot's
`base_link` stands at `world_T_robot_base`; the torso link (the arm base frame of
mapping/arm_kinematics.py) sits on it at the held `torso_angle` (sim.arm_chain); the appliance
frame (the sim world of a generation run) is at `world_T_appliance`, typically from a
registration (mapping/registration.py). So `vis_T_base = world_T_torso`, `sim_T_base =
appliance_T_torso` and `T_map = mapping.frames.t_map(vis_T_base, sim_T_base) = world_T_appliance`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from mapping.frames import t_map
from operator_ui.errors import CellLayoutError
from sim.arm_chain import TORSO_LIMITS, robot_base_T_torso
from sim.arm_limits import SDA5F_LIMITS
from sim.arm_urdf import tool0_T_palm
from sim.transforms import (
    invert,
    is_rigid_transform,
    se3_from_wxyz_position,
    wxyz_position_from_se3,
)

CELL_SCHEMA = "atconsole.cell"
CELL_VERSION = 2


@dataclass(frozen=True)
class CellLayout:
    """A validated cell. Poses are 4x4 (m); `torso_angle` rad; `home_arm_positions` (7,) rad,
    wire order S..T. `source`: the file it was read from."""

    name: str
    appliance_path: Path
    arm_urdf_path: Path
    hand_urdf_path: Path
    world_T_robot_base: NDArray[np.float64]
    world_T_appliance: NDArray[np.float64]
    torso_angle: float
    tool0_T_palm: NDArray[np.float64]
    home_arm_positions: tuple[float, ...]
    source: Path | None = None

    @property
    def world_T_torso(self) -> NDArray[np.float64]:
        """The arm base frame (the torso link) in the cell world."""
        return self.world_T_robot_base @ robot_base_T_torso(self.torso_angle)

    @property
    def vis_T_base(self) -> NDArray[np.float64]:
        """The arm base (torso link) in the vis world (= the cell world)."""
        return self.world_T_torso

    @property
    def appliance_T_base(self) -> NDArray[np.float64]:
        """The arm base (torso link) in the appliance frame."""
        return invert(self.world_T_appliance) @ self.world_T_torso

    @property
    def sim_T_base(self) -> NDArray[np.float64]:
        """The arm base in the sim world (= the appliance frame)."""
        return self.appliance_T_base

    @property
    def t_map(self) -> NDArray[np.float64]:
        """T_map = T_base^vis (T_base^sim)^-1 (section III-C): vis_T_appliance."""
        return t_map(self.vis_T_base, self.sim_T_base)

    def with_appliance_pose(self, world_T_appliance: NDArray[np.float64]) -> CellLayout:
        """The same cell with the appliance at `world_T_appliance` (4x4, e.g. registered)."""
        pose = np.asarray(world_T_appliance, dtype=np.float64)
        if pose.shape != (4, 4) or not is_rigid_transform(pose):
            raise CellLayoutError("world_T_appliance must be a rigid 4x4 transform")
        return dataclasses.replace(self, world_T_appliance=pose.copy())


def _pose(data: Any, where: str) -> NDArray[np.float64]:
    if not isinstance(data, dict):
        raise CellLayoutError(f"{where}: expected a mapping with 'position' and 'wxyz'")
    try:
        position = np.asarray(data["position"], dtype=np.float64)
        wxyz = np.asarray(data["wxyz"], dtype=np.float64)
    except KeyError as e:
        raise CellLayoutError(f"{where}: missing key {e.args[0]!r}") from e
    except (TypeError, ValueError) as e:
        raise CellLayoutError(f"{where}: 'position' and 'wxyz' must be lists of numbers") from e
    if position.shape != (3,) or wxyz.shape != (4,):
        raise CellLayoutError(f"{where}: 'position' needs 3 numbers (m) and 'wxyz' 4")
    if not (np.all(np.isfinite(position)) and np.all(np.isfinite(wxyz))):
        raise CellLayoutError(f"{where}: contains NaN or inf")
    norm = float(np.linalg.norm(wxyz))
    if not 0.99 < norm < 1.01:
        raise CellLayoutError(f"{where}: quaternion 'wxyz' must have unit norm, has {norm:.4f}")
    pose = se3_from_wxyz_position(wxyz / norm, position)
    if not is_rigid_transform(pose):
        raise CellLayoutError(f"{where}: not a rigid transform")
    return pose


def _file(base: Path, data: dict[str, Any], key: str) -> Path:
    value = data.get(key)
    if not isinstance(value, str):
        raise CellLayoutError(f"cell file: {key!r} must be a path relative to the file")
    path = (base / value).resolve()
    if not path.is_file():
        raise CellLayoutError(f"cell file: {key!r} points to {path}, which does not exist")
    return path


def _torso_angle(data: dict[str, Any], where: str) -> float:
    value = data.get("torso_angle", 0.0)
    low, high = TORSO_LIMITS
    if not (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and np.isfinite(value)
        and low <= value <= high
    ):
        raise CellLayoutError(
            f"{where}: 'torso_angle' {value!r} invalid (accepted: a number in {low}..{high} rad)"
        )
    return float(value)


def _home(data: dict[str, Any], where: str) -> tuple[float, ...]:
    home = data.get("home_arm_positions", [0.0] * SDA5F_LIMITS.joint_count)
    try:
        home_q = np.asarray(home, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise CellLayoutError(f"{where}: 'home_arm_positions' must be numbers (rad)") from e
    lower, upper = np.asarray(SDA5F_LIMITS.lower), np.asarray(SDA5F_LIMITS.upper)
    if home_q.shape != lower.shape or not np.all((home_q >= lower) & (home_q <= upper)):
        raise CellLayoutError(
            f"{where}: 'home_arm_positions' must be {lower.size} angles (rad) within the joint "
            f"limits {list(zip(lower.round(3), upper.round(3), strict=True))}"
        )
    return tuple(float(v) for v in home_q)


def load(path: str | Path) -> CellLayout:
    """Read and validate a cell YAML file; raises CellLayoutError saying what is wrong."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        raise CellLayoutError(f"cannot read cell file {path}: {e}") from e
    if not isinstance(data, dict) or data.get("schema") != CELL_SCHEMA:
        raise CellLayoutError(f"{path}: not a cell file (expected schema: {CELL_SCHEMA})")
    if data.get("version") != CELL_VERSION:
        hint = (
            " (version 1 placed the old in-line arm model's base; give world_T_robot_base, "
            "world_T_appliance and torso_angle instead)"
            if data.get("version") == 1
            else ""
        )
        raise CellLayoutError(
            f"{path}: unsupported version {data.get('version')!r} (accepted: {CELL_VERSION}){hint}"
        )
    mounting = data.get("tool0_T_palm")
    palm = tool0_T_palm() if mounting is None else _pose(mounting, f"{path}: tool0_T_palm")
    base = path.parent
    return CellLayout(
        name=str(data.get("name", path.stem)),
        appliance_path=_file(base, data, "appliance"),
        arm_urdf_path=_file(base, data, "arm_urdf"),
        hand_urdf_path=_file(base, data, "hand_urdf"),
        world_T_robot_base=_pose(data.get("world_T_robot_base"), f"{path}: world_T_robot_base"),
        world_T_appliance=_pose(data.get("world_T_appliance"), f"{path}: world_T_appliance"),
        torso_angle=_torso_angle(data, str(path)),
        tool0_T_palm=palm,
        home_arm_positions=_home(data, str(path)),
        source=path.resolve(),
    )


def pose_entry(pose: NDArray[np.float64]) -> dict[str, list[float]]:
    """A 4x4 pose as a cell file's {position, wxyz} mapping."""
    wxyz, position = wxyz_position_from_se3(pose)
    return {"position": [float(v) for v in position], "wxyz": [float(v) for v in wxyz]}


def default_cell_path() -> Path:
    """The shipped cell layout (assets/cell/default_cell.yaml)."""
    from assets import asset_path

    return asset_path("cell", "default_cell.yaml")


def cell_path(setting: str) -> Path:
    """The cell file to use: the `ATCONSOLE_CELL` setting's path, or the shipped default."""
    return Path(setting) if setting else default_cell_path()
