"""The robot cell layout: where the arm base stands in the appliance frame, and the vis world.

Vis world = the arm base frame (z up), so `vis_T_base` is the identity by default; the sim world
of a generation run is the appliance frame, so `sim_T_base = appliance_T_base` and
`T_map = mapping.frames.t_map(vis_T_base, sim_T_base)` maps appliance-frame poses into the scene.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from drivers.arm.sda5f_limits import SDA5F_LIMITS
from mapping.frames import is_rigid_transform, se3_from_wxyz_position, t_map
from operator_ui.errors import CellLayoutError

CELL_SCHEMA = "atconsole.cell"
CELL_VERSION = 1


@dataclass(frozen=True)
class CellLayout:
    """A validated cell. Poses are 4x4 (m); `home_arm_positions` (7,) rad, wire order S..T."""

    name: str
    appliance_path: Path
    arm_urdf_path: Path
    hand_urdf_path: Path
    appliance_T_base: NDArray[np.float64]
    vis_T_base: NDArray[np.float64]
    home_arm_positions: tuple[float, ...]

    @property
    def sim_T_base(self) -> NDArray[np.float64]:
        """The arm base in the sim world (= the appliance frame)."""
        return self.appliance_T_base

    @property
    def t_map(self) -> NDArray[np.float64]:
        """T_map = T_base^vis (T_base^sim)^-1 (section III-C): vis_T_appliance."""
        return t_map(self.vis_T_base, self.sim_T_base)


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


def load(path: str | Path) -> CellLayout:
    """Read and validate a cell YAML file; raises CellLayoutError saying what is wrong."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as e:
        raise CellLayoutError(f"cannot read cell file {path}: {e}") from e
    if not isinstance(data, dict) or data.get("schema") != CELL_SCHEMA:
        raise CellLayoutError(f"{path}: not a cell file (expected schema: {CELL_SCHEMA})")
    if data.get("version") != CELL_VERSION:
        raise CellLayoutError(
            f"{path}: unsupported version {data.get('version')!r} (accepted: {CELL_VERSION})"
        )
    home = data.get("home_arm_positions", [0.0] * SDA5F_LIMITS.joint_count)
    try:
        home_q = np.asarray(home, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise CellLayoutError(f"{path}: 'home_arm_positions' must be numbers (rad)") from e
    lower, upper = np.asarray(SDA5F_LIMITS.lower), np.asarray(SDA5F_LIMITS.upper)
    if home_q.shape != lower.shape or not np.all((home_q >= lower) & (home_q <= upper)):
        raise CellLayoutError(
            f"{path}: 'home_arm_positions' must be {lower.size} angles (rad) within the joint "
            f"limits {list(zip(lower.round(3), upper.round(3), strict=True))}"
        )
    base = path.parent
    return CellLayout(
        name=str(data.get("name", path.stem)),
        appliance_path=_file(base, data, "appliance"),
        arm_urdf_path=_file(base, data, "arm_urdf"),
        hand_urdf_path=_file(base, data, "hand_urdf"),
        appliance_T_base=_pose(data.get("appliance_T_base"), f"{path}: appliance_T_base"),
        vis_T_base=_pose(data.get("vis_T_base"), f"{path}: vis_T_base"),
        home_arm_positions=tuple(float(v) for v in home_q),
    )


def default_cell_path() -> Path:
    """The shipped cell layout (assets/cell/default_cell.yaml)."""
    from assets import asset_path

    return asset_path("cell", "default_cell.yaml")
