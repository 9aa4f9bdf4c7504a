"""The ATs demonstrations refer to: the locked one an episode starts with, and a replayed
episode's AT as the scene places it."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from operator_ui import ConsoleScene
from server.demos.service import EpisodeTarget
from server.storage import NotFoundError, Store


def episode_target(store: Store) -> EpisodeTarget | None:
    """The locked AT and its scores, for the episode being started."""
    lock = store.get_lock()
    if lock.at_id is None:
        return None
    at = store.get_at(lock.at_id).template
    component = store.get_component(lock.component_id).name if lock.component_id else None
    scores = {"d_h": at.d_h, "d_h_normalized": at.d_h_normalized, "caging": at.caging,
              "robustness": at.robustness, "quality": at.quality}  # fmt: skip
    return EpisodeTarget(lock.at_id, at.id, component, scores)


def place_at(
    store: Store, scene: ConsoleScene, at_id: int
) -> tuple[str, Any, NDArray[np.float64]] | None:
    """An AT of a replayed episode as the scene places it: (component, template,
    vis_T_object), or None if it is gone or its component is not in the scene."""
    try:
        at = store.get_at(at_id)
        name = store.get_component(at.component_id).name
        return name, at.template, scene.vis_T_object(name)
    except (NotFoundError, KeyError):
        return None
