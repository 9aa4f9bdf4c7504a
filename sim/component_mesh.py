"""Loading and validating component meshes (any shape, 2-40 cm, watertight or not)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import NDArray

from sim.errors import MeshError

logger = logging.getLogger(__name__)

UNIT_SCALE = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
MIN_EXTENT_M = 0.02
MAX_EXTENT_M = 0.40
MAX_VERTICES = 131_072  # PyBullet refuses larger collision meshes
MAX_FACES = 262_144
ACCEPTED = (
    "a triangle mesh (STL, OBJ, PLY, GLB) with finite vertices, 4+ faces, largest extent 2-40 cm"
)


def load_component_mesh(
    path: str | Path, units: str = "m", name: str | None = None
) -> trimesh.Trimesh:
    """Load a component mesh file, convert to metres and validate it.

    Raises MeshError saying what is wrong (unreadable, empty, NaN, degenerate, too small/large)
    and naming the file `name` (default: the file's own name).
    """
    path = Path(path)
    name = name or path.name
    if units not in UNIT_SCALE:
        raise MeshError(f"unknown units {units!r} (accepted: {sorted(UNIT_SCALE)})")
    try:
        loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as e:  # trimesh raises bare IndexError/AssertionError/ValueError on bad files
        raise MeshError(
            f"cannot parse mesh {name}: {type(e).__name__}: {e}; expected {ACCEPTED}"
        ) from e
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshError(f"{name} holds no triangle mesh; expected {ACCEPTED}")
    _validate_arrays(np.asarray(loaded.vertices), np.asarray(loaded.faces), name)
    mesh = trimesh.Trimesh(
        np.asarray(loaded.vertices) * UNIT_SCALE[units], np.asarray(loaded.faces), process=True
    )
    validate_component_mesh(mesh, name=name)
    return mesh


def validate_component_mesh(mesh: trimesh.Trimesh, name: str = "mesh") -> None:
    """Raise MeshError unless `mesh` (in metres) is usable for generation."""
    vertices = np.asarray(mesh.vertices)
    faces = np.asarray(mesh.faces)
    _validate_arrays(vertices, faces, name)
    areas = mesh.area_faces
    if not np.any(areas > 1e-12):
        raise MeshError(f"{name} has only degenerate (zero-area) faces")
    extent = float(np.max(mesh.extents))
    if not MIN_EXTENT_M <= extent <= MAX_EXTENT_M:
        raise MeshError(
            f"{name} has largest extent {extent * 100:.2f} cm; accepted 2-40 cm (check the units)"
        )
    if np.min(mesh.extents) < 1e-4:
        raise MeshError(
            f"{name} is flat (smallest extent {np.min(mesh.extents) * 1000:.3f} mm); "
            "give it thickness"
        )


def _validate_arrays(vertices: NDArray[np.float64], faces: NDArray[np.int64], name: str) -> None:
    if len(vertices) == 0 or len(faces) < 4:
        raise MeshError(
            f"{name} has {len(vertices)} vertices and {len(faces)} faces; expected {ACCEPTED}"
        )
    if not np.all(np.isfinite(vertices)):
        raise MeshError(
            f"{name} has non-finite (NaN or inf) vertex coordinates; expected {ACCEPTED}"
        )
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshError(f"{name} has face indices outside its {len(vertices)} vertices")
    if len(vertices) > MAX_VERTICES or len(faces) > MAX_FACES:
        raise MeshError(
            f"{name} has {len(vertices)} vertices / {len(faces)} faces; "
            f"at most {MAX_VERTICES} vertices "
            f"and {MAX_FACES} faces are accepted (simplify the mesh)"
        )


def mesh_center_of_mass(mesh: trimesh.Trimesh) -> NDArray[np.float64]:
    """COM (3,) m: of a uniform solid if the mesh encloses a volume, else the area centroid."""
    if mesh.is_volume:
        return np.asarray(mesh.center_mass, dtype=np.float64)
    logger.info("mesh is not a closed volume: using the area-weighted surface centroid as COM")
    triangles_centers = mesh.triangles_center
    weights = mesh.area_faces
    return np.asarray(
        (triangles_centers * weights[:, None]).sum(axis=0) / weights.sum(), dtype=np.float64
    )


def outward_face_normals(mesh: trimesh.Trimesh, com: NDArray[np.float64]) -> NDArray[np.float64]:
    """Face normals (F, 3) pointing out of the object.

    For closed volumes trimesh's winding is trusted; for open meshes a normal pointing towards the
    COM is flipped (a heuristic that is exact for star-shaped parts).
    """
    normals = np.asarray(mesh.face_normals, dtype=np.float64)
    if mesh.is_volume:
        return normals
    to_face = mesh.triangles_center - com
    flip = np.einsum("ij,ij->i", normals, to_face) < 0
    normals = normals.copy()
    normals[flip] *= -1.0
    return normals
