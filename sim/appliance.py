"""Appliance data: housing panels and components (mesh, mass, COM, pose, extraction direction)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from sim.errors import AssetError
from sim.retention import Retention, retention_from_dict
from sim.transforms import se3_from_wxyz_position

APPLIANCE_SCHEMA = "atconsole.appliance"
APPLIANCE_VERSION = 1


@dataclass(frozen=True)
class Panel:
    """A box-shaped piece of the housing (sheet-metal panel or bracket), in the appliance frame.

    `size` (3,) m full extents, `appliance_T_panel` 4x4 pose of its centre.
    """

    name: str
    size: tuple[float, float, float]
    appliance_T_panel: NDArray[np.float64]


@dataclass(frozen=True)
class Component:
    """A component to extract. `com_object` (3,) m in the object (mesh) frame;
    `appliance_T_object` 4x4; `extraction_direction` (3,) unit vector in the appliance frame;
    `retention` how its fixture holds it (None: not declared)."""

    name: str
    description: str
    mesh_path: Path
    mass: float
    com_object: NDArray[np.float64]
    appliance_T_object: NDArray[np.float64]
    extraction_direction: NDArray[np.float64]
    material: str
    retention: Retention | None = None


@dataclass(frozen=True)
class Appliance:
    name: str
    description: str
    panels: tuple[Panel, ...]
    components: tuple[Component, ...]

    def component(self, name: str) -> Component:
        for component in self.components:
            if component.name == name:
                return component
        raise AssetError(
            f"appliance {self.name!r} has no component {name!r} "
            f"(accepted: {[c.name for c in self.components]})"
        )


def _vector(data: dict[str, Any], key: str, where: str, length: int = 3) -> NDArray[np.float64]:
    try:
        value = np.asarray(data[key], dtype=np.float64)
    except KeyError as e:
        raise AssetError(f"{where}: missing key {key!r}") from e
    except (TypeError, ValueError) as e:
        raise AssetError(f"{where}: {key!r} must be a list of {length} numbers") from e
    if value.shape != (length,) or not np.all(np.isfinite(value)):
        raise AssetError(
            f"{where}: {key!r} must be a list of {length} finite numbers, got {data[key]!r}"
        )
    return value


def _pose(data: dict[str, Any], where: str) -> NDArray[np.float64]:
    position = _vector(data, "position", where)
    wxyz = _vector(data, "wxyz", where, 4)
    norm = float(np.linalg.norm(wxyz))
    if not 0.99 < norm < 1.01:
        raise AssetError(f"{where}: quaternion 'wxyz' must have unit norm, has {norm:.4f}")
    return se3_from_wxyz_position(wxyz / norm, position)


def load(path: str | Path) -> Appliance:
    """Load an appliance YAML file (as sim/microwave_builder.py writes it); mesh paths are relative
    to the file."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as e:
        raise AssetError(f"cannot read appliance file {path}: {e}") from e
    if not isinstance(data, dict) or data.get("schema") != APPLIANCE_SCHEMA:
        raise AssetError(f"{path}: not an appliance file (expected schema: {APPLIANCE_SCHEMA})")
    if data.get("version") != APPLIANCE_VERSION:
        raise AssetError(
            f"{path}: unsupported version {data.get('version')!r} (accepted: {APPLIANCE_VERSION})"
        )
    try:
        panels = tuple(
            Panel(
                name=str(p["name"]),
                size=tuple(float(v) for v in _vector(p, "size", f"panel {p.get('name')}")),  # type: ignore[arg-type]
                appliance_T_panel=_pose(p["pose"], f"panel {p['name']}"),
            )
            for p in data["housing"]["panels"]
        )
        components = []
        for c in data["components"]:
            where = f"component {c.get('name')}"
            direction = _vector(c, "extraction_direction", where)
            mass = float(c["mass"])
            if not mass > 0:
                raise AssetError(f"{where}: mass must be > 0 kg, got {mass}")
            components.append(
                Component(
                    name=str(c["name"]),
                    description=str(c.get("description", "")),
                    mesh_path=path.parent / str(c["mesh"]),
                    mass=mass,
                    com_object=_vector(c, "com", where),
                    appliance_T_object=_pose(c["pose"], where),
                    extraction_direction=direction / np.linalg.norm(direction),
                    material=str(c.get("material", "")),
                    retention=None
                    if c.get("retention") is None
                    else retention_from_dict(c["retention"], where),
                )
            )
    except (KeyError, TypeError) as e:
        raise AssetError(f"{path}: malformed appliance file ({type(e).__name__}: {e})") from e
    return Appliance(
        name=str(data["name"]),
        description=str(data.get("description", "")),
        panels=panels,
        components=tuple(components),
    )
