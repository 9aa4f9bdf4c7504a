"""The sim -> vis mapping T_map of section III-C (the rigid-transform helpers: sim/transforms.py).

Convention (docs/conventions.md): `a_T_b` is a 4x4 float64 matrix that maps homogeneous points
expressed in frame b into frame a; quaternions are (w, x, y, z); positions are in metres.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from sim.transforms import Matrix4, invert


def t_map(vis_T_base: ArrayLike, sim_T_base: ArrayLike) -> Matrix4:
    """T_map = T_base^vis (T_base^sim)^-1: maps poses in the simulator's world to the vis world."""
    return np.asarray(vis_T_base, dtype=np.float64) @ invert(sim_T_base)


def transform_sim_to_vis(t_map_matrix: ArrayLike, sim_T_body: ArrayLike) -> Matrix4:
    """T_body^vis = T_map T_body^sim."""
    return np.asarray(t_map_matrix, dtype=np.float64) @ np.asarray(sim_T_body, dtype=np.float64)


__all__ = ["t_map", "transform_sim_to_vis"]
