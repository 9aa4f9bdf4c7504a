"""The scene of a generation run: the part, its environment, mass and extraction direction."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sim.appliance import Appliance
from sim.component_mesh import load_component_mesh, mesh_center_of_mass
from sim.errors import SimError
from sim.physics_scene import BoxObstacle, MeshBody
from sim.retention import Retention
from sim.wrist import WristCylinder


@dataclass(frozen=True)
class SceneSpec:
    """Everything a worker needs to rebuild the trial scene (picklable)."""

    component: str
    appliance: str | None
    target: MeshBody
    com_object: NDArray[np.float64]
    boxes: tuple[BoxObstacle, ...] = ()
    obstacles: tuple[MeshBody, ...] = ()
    hand_urdf: str = ""
    mass: float = 0.3  # kg
    extraction_direction: tuple[float, float, float] = (0.0, 0.0, 1.0)  # unit, world frame
    wrist: tuple[WristCylinder, ...] = ()  # the wrist behind the hand; () = DEFAULT_WRIST
    retention: Retention | None = None  # how its fixture holds it (appliance YAML)

    @property
    def key(self) -> str:
        """Content hash identifying the scene (mesh, pose, COM, environment)."""
        digest = hashlib.sha256()
        for array in (
            self.target.vertices,
            self.target.faces,
            self.target.world_T_body,
            self.com_object,
        ):
            digest.update(np.ascontiguousarray(array).tobytes())
        digest.update(np.asarray([self.mass, *self.extraction_direction]).tobytes())
        for box in self.boxes:
            digest.update(
                np.asarray(box.size).tobytes() + np.ascontiguousarray(box.world_T_box).tobytes()
            )
        for body in self.obstacles:
            digest.update(
                np.ascontiguousarray(body.vertices).tobytes()
                + np.ascontiguousarray(body.world_T_body).tobytes()
            )
        for cylinder in self.wrist:  # none for the default wrist: its keys stay as they were
            digest.update(
                np.asarray([cylinder.radius, cylinder.length]).tobytes()
                + np.ascontiguousarray(cylinder.palm_T_cylinder).tobytes()
            )
        if self.retention is not None:  # none for a free part: its keys stay as they were
            digest.update(repr(self.retention.to_dict()).encode())
        return digest.hexdigest()

    @property
    def mesh_sha256(self) -> str:
        digest = hashlib.sha256(np.ascontiguousarray(self.target.vertices).tobytes())
        digest.update(np.ascontiguousarray(self.target.faces).tobytes())
        return digest.hexdigest()


def default_hand_urdf() -> str:
    from assets import asset_path

    return str(asset_path("hand", "dhand5st.urdf"))


def appliance_scene_specs(
    appliance: Appliance, names: Sequence[str] | None = None
) -> list[SceneSpec]:
    """One scene per component: the housing panels and the other components are the environment.

    World frame = appliance frame.
    """
    meshes = {c.name: load_component_mesh(c.mesh_path) for c in appliance.components}
    boxes = tuple(BoxObstacle(p.size, p.appliance_T_panel) for p in appliance.panels)
    specs = []
    for component in appliance.components:
        if names is not None and component.name not in names:
            continue
        mesh = meshes[component.name]
        others = tuple(
            MeshBody(
                np.asarray(meshes[o.name].vertices),
                np.asarray(meshes[o.name].faces),
                o.appliance_T_object,
            )
            for o in appliance.components
            if o.name != component.name
        )
        specs.append(
            SceneSpec(
                component=component.name,
                appliance=appliance.name,
                target=MeshBody(
                    np.asarray(mesh.vertices), np.asarray(mesh.faces), component.appliance_T_object
                ),
                com_object=component.com_object,
                boxes=boxes,
                obstacles=others,
                hand_urdf=default_hand_urdf(),
                mass=component.mass,
                extraction_direction=extraction_unit_vector(component.extraction_direction),
                retention=component.retention,
            )
        )
    return specs


def extraction_unit_vector(
    vector: Sequence[float] | NDArray[np.float64],
) -> tuple[float, float, float]:
    """An extraction direction as a unit vector; SimError unless it is finite and non-zero."""
    v = np.asarray(vector, dtype=np.float64)
    norm = float(np.linalg.norm(v))
    if not np.all(np.isfinite(v)) or norm < 1e-9:
        raise SimError(f"extraction direction {list(vector)} is not a non-zero finite vector")
    return tuple(float(x) for x in v / norm)  # type: ignore[return-value]


def mesh_scene_spec(
    path: str | Path,
    units: str = "m",
    com: Sequence[float] | None = None,
    name: str | None = None,
    mass: float = 0.3,
    extraction_direction: Sequence[float] = (0.0, 0.0, 1.0),
) -> SceneSpec:
    """A free-standing component (no housing): world frame = object frame; `mass` kg and the
    extraction direction (object frame) are those of its validation."""
    if not (np.isfinite(mass) and mass > 0):
        raise SimError(f"mass must be a positive number of kg, got {mass}")
    mesh = load_component_mesh(path, units)
    com_object = np.asarray(com, dtype=np.float64) if com is not None else mesh_center_of_mass(mesh)
    return SceneSpec(
        component=name or Path(path).stem,
        appliance=None,
        target=MeshBody(np.asarray(mesh.vertices), np.asarray(mesh.faces), np.eye(4)),
        com_object=com_object,
        hand_urdf=default_hand_urdf(),
        mass=float(mass),
        extraction_direction=extraction_unit_vector(extraction_direction),
    )
