"""The generation scene of a stored component: its mesh, the housing and its neighbours."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from server.errors import ServerError
from server.storage import ComponentRecord, Store
from sim.physics_scene import BoxObstacle, MeshBody
from sim.retention import Retention
from sim.scene_spec import SceneSpec, default_hand_urdf, extraction_unit_vector
from sim.wrist import WristCylinder


class GenerationJobError(ServerError, RuntimeError):
    """A generation job cannot run (its component's data is missing or unusable)."""


def _mesh_body(store: Store, component: ComponentRecord, world_T_body: np.ndarray) -> MeshBody:
    from sim.component_mesh import load_component_mesh

    path = store.mesh_path(component)
    if not path.is_file():
        raise GenerationJobError(
            f"mesh file {component.mesh_file} of component {component.name!r} "
            f"(id {component.id}) is missing from the data dir {store.data_dir}"
        )
    mesh = load_component_mesh(path, component.mesh_units)
    return MeshBody(np.asarray(mesh.vertices), np.asarray(mesh.faces), world_T_body)


def _retention(appliance_source: str, component: ComponentRecord) -> Retention | None:
    """How a shipped component's fixture holds it (its appliance YAML); an upload declares
    none, so it is validated free of any retention but its housing's."""
    if component.source != "shipped":
        return None
    from sim import appliance as appliance_data

    declared = appliance_data.load(Path(appliance_source)).components
    return next((c.retention for c in declared if c.name == component.name), None)


def scene_spec_for_component(
    store: Store, component_id: int, wrist: tuple[WristCylinder, ...] = ()
) -> SceneSpec:
    """The generation scene of a stored component, with `wrist` behind the hand (() = the
    default mounting's flange).

    In an appliance (world = appliance frame): the housing panels and the appliance's other
    components are the environment; a component with the same name is left out (an upload of
    that name replaces it). Free-standing (world = object frame): no environment.
    """
    component = store.get_component(component_id)
    if component.appliance_id is None:
        return SceneSpec(
            component=component.name,
            appliance=None,
            target=_mesh_body(store, component, np.eye(4)),
            com_object=component.com_object,
            hand_urdf=default_hand_urdf(),
            mass=component.mass,
            extraction_direction=extraction_unit_vector(component.extraction_direction),
            wrist=wrist,
        )
    appliance = store.get_appliance(component.appliance_id)
    others = [
        c
        for c in store.list_components(appliance.id)
        if c.id != component.id and c.name != component.name
    ]
    return SceneSpec(
        component=component.name,
        appliance=appliance.name,
        target=_mesh_body(store, component, component.appliance_T_object),
        com_object=component.com_object,
        boxes=tuple(BoxObstacle(p.size, p.appliance_T_panel) for p in appliance.panels),
        obstacles=tuple(_mesh_body(store, c, c.appliance_T_object) for c in others),
        hand_urdf=default_hand_urdf(),
        mass=component.mass,
        extraction_direction=extraction_unit_vector(component.extraction_direction),
        wrist=wrist,
        retention=_retention(appliance.source_path, component),
    )


__all__ = ["GenerationJobError", "scene_spec_for_component"]
