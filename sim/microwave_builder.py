"""Builds the shipped microwave: sheet-metal housing panels and the meshes of components A, B, C.

Appliance frame: origin at the centre of the casing's underside, +x to the right when facing the
door, +y towards the back, +z up. The outer casing is 520 x 380 x 300 mm of 1.0 mm steel; its
U-cover is removed over the electronics bay (x in [21, 259] mm), which is the access opening.

- A: high-voltage capacitor block held in a sheet-metal sleeve on the cavity wall; it slides out
  sideways (+x) through the sleeve's narrow slot (3 mm clearance above and below).
- B: control board assembly standing in two plastic edge clips; wide and flat, its edges fragile;
  lifted out upwards (+z).
- C: high-voltage transformer, 2.4 kg, bolted by its flange onto two 30 mm posts on the bay floor
  under A, deep in the housing; lifted out upwards (+z).

Run `python -m sim.microwave_builder [OUT_DIR]` to regenerate assets/appliances/microwave/.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypedDict, cast

import numpy as np
import trimesh
import yaml
from numpy.typing import ArrayLike, NDArray

from sim.appliance import APPLIANCE_SCHEMA, APPLIANCE_VERSION

SHEET = 0.001  # m, casing steel
BRACKET = 0.0015  # m, bracket steel
WIDTH, DEPTH, HEIGHT = 0.52, 0.38, 0.30
CAVITY_WALL_X = 0.020  # inner cooking-cavity wall facing the electronics bay

# trimesh.transformations leaves these two unannotated; typed here (both give a 4x4 matrix)
_translation_matrix = cast(
    Callable[[ArrayLike], NDArray[np.float64]], trimesh.transformations.translation_matrix
)
_rotation_matrix = cast(
    Callable[[float, ArrayLike], NDArray[np.float64]], trimesh.transformations.rotation_matrix
)


def _panel(
    name: str, size: tuple[float, float, float], center: tuple[float, float, float]
) -> dict[str, Any]:
    return {
        "name": name,
        "size": [round(float(v), 6) for v in size],
        "pose": {"position": [round(float(v), 6) for v in center], "wxyz": [1.0, 0.0, 0.0, 0.0]},
    }


def _box_between(
    name: str, lo: tuple[float, float, float], hi: tuple[float, float, float]
) -> dict[str, Any]:
    lo_a, hi_a = np.asarray(lo), np.asarray(hi)
    return _panel(name, tuple(hi_a - lo_a), tuple((lo_a + hi_a) / 2))


def housing_panels() -> list[dict[str, Any]]:
    """Casing, cavity wall and brackets as axis-aligned boxes (appliance frame, m)."""
    w, d, h, t = WIDTH / 2, DEPTH / 2, HEIGHT, SHEET
    bay_x0 = CAVITY_WALL_X
    return [
        _box_between("casing_bottom", (-w, -d, 0.0), (w, d, t)),
        _box_between("casing_back", (-w, d - t, t), (w, d, h)),
        _box_between("casing_front", (-w, -d, t), (w, -d + t, h)),
        _box_between("casing_left", (-w, -d + t, t), (-w + t, d - t, h)),
        _box_between("casing_right", (w - t, -d + t, t), (w, d - t, h)),
        # U-cover kept over the cooking cavity only: the bay above x > bay_x0 is the access opening.
        _box_between("cover_top_over_cavity", (-w, -d, h - t), (bay_x0, d, h)),
        _box_between("cavity_wall", (bay_x0, -d + t, t), (bay_x0 + t, d - t, h - t)),
        # A's sleeve: top, bottom and front plates 15 mm deep, 3 mm clearance around A.
        _box_between(
            "bracket_A_top", (bay_x0 + t, -0.028, 0.2280), (bay_x0 + 0.016, 0.028, 0.2280 + BRACKET)
        ),
        _box_between(
            "bracket_A_bottom", (bay_x0 + t, -0.028, 0.1705), (bay_x0 + 0.016, 0.028, 0.1720)
        ),
        _box_between(
            "bracket_A_front", (bay_x0 + t, -0.0280, 0.1705), (bay_x0 + 0.016, -0.0265, 0.2295)
        ),
        # B's shelf and two edge clips (plastic, 2 mm), the board stands between the clip plates.
        _box_between("shelf_B", (bay_x0 + t, -0.165, 0.0860), (w - t, -0.095, 0.0880)),
        _box_between("clip_B_left_front", (0.089, -0.1385, 0.0880), (0.109, -0.1365, 0.1130)),
        _box_between("clip_B_left_back", (0.089, -0.1279, 0.0880), (0.109, -0.1259, 0.1130)),
        _box_between("clip_B_right_front", (0.171, -0.1385, 0.0880), (0.191, -0.1365, 0.1130)),
        _box_between("clip_B_right_back", (0.171, -0.1279, 0.0880), (0.191, -0.1259, 0.1130)),
        # C's two mounting posts, 30 mm tall, its flange ends bolted on top.
        _box_between("post_C_left", (0.0920, 0.0070, t), (0.1020, 0.0530, 0.0310)),
        _box_between("post_C_right", (0.1780, 0.0070, t), (0.1880, 0.0530, 0.0310)),
    ]


def _union(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    mesh: trimesh.Trimesh = trimesh.boolean.union(parts, engine="manifold")
    mesh.merge_vertices()
    return mesh


def _box(
    extents: tuple[float, float, float], center: tuple[float, float, float]
) -> trimesh.Trimesh:
    box: trimesh.Trimesh = trimesh.creation.box(
        extents=extents, transform=_translation_matrix(center)
    )
    return box


def component_a() -> trimesh.Trimesh:
    """HV capacitor pack 110 x 44 x 50 mm, rounded long edges, two terminal posts (+x end)."""
    body = _box((0.110, 0.044, 0.050), (0.0, 0.0, 0.0))
    edges = [
        trimesh.creation.cylinder(
            radius=0.006,
            height=0.110,
            sections=16,
            transform=_translation_matrix((0.0, sy * 0.016, sz * 0.019))
            @ _rotation_matrix(np.pi / 2, [0, 1, 0]),
        )
        for sy in (-1, 1)
        for sz in (-1, 1)
    ]
    posts = [_box((0.008, 0.006, 0.010), (0.0590, sy * 0.012, 0.010)) for sy in (-1, 1)]
    return _union([body, *edges, *posts])


def component_b() -> trimesh.Trimesh:
    """Control board assembly: 110 x 16 x 80 mm envelope, 1.6 mm board on a 6 mm plastic carrier
    with relays and a capacitor on its back face (+y)."""
    carrier = _box((0.110, 0.006, 0.080), (0.0, -0.005, 0.0))
    board = _box((0.106, 0.0016, 0.076), (0.0, -0.0012, 0.0))
    parts = [
        _box((0.020, 0.010, 0.016), (-0.030, 0.0050, 0.015)),
        _box((0.020, 0.010, 0.016), (0.000, 0.0050, 0.015)),
        _box((0.018, 0.008, 0.022), (0.032, 0.0040, 0.000)),
        trimesh.creation.cylinder(
            radius=0.007,
            height=0.011,
            sections=20,
            transform=_translation_matrix((-0.020, 0.0045, -0.018))
            @ _rotation_matrix(np.pi / 2, [1, 0, 0]),
        ),
    ]
    return _union([carrier, board, *parts])


def component_c() -> trimesh.Trimesh:
    """HV transformer: laminated core 72 x 46 x 50 mm, windings bulging 4 mm front and back,
    and a 96 x 46 x 4 mm mounting flange at its base."""
    core = _box((0.072, 0.046, 0.050), (0.0, 0.0, 0.0))
    windings = _box((0.040, 0.054, 0.038), (0.0, 0.0, 0.002))
    flange = _box((0.096, 0.046, 0.004), (0.0, 0.0, -0.027))
    return _union([core, windings, flange])


class _ComponentSpec(TypedDict):
    """One component of COMPONENTS: what build() writes of it to microwave.yaml."""

    name: str
    description: str
    build: Callable[[], trimesh.Trimesh]
    mass: float
    material: str
    position: tuple[float, float, float]
    extraction_direction: list[float]
    retention: dict[str, Any]


COMPONENTS: tuple[_ComponentSpec, ...] = (
    {
        "name": "A",
        "description": "HV capacitor block in a sleeve on the cavity wall; "
        "extract sideways through the narrow slot",
        "build": component_a,
        "mass": 0.32,
        "material": "aluminium can, plastic terminals",
        # Slot sleeve: A's inner end touches the cavity wall, 15 mm inside the sleeve.
        "position": (CAVITY_WALL_X + SHEET + 0.0550 + 0.0005, 0.0, 0.2000),
        "extraction_direction": [1.0, 0.0, 0.0],
        # The sleeve's top and bottom plates clamp A's inner 15 mm (object frame x = -0.048).
        "retention": {
            "kind": "sleeve_friction",
            "points": [[-0.048, 0.0, 0.025], [-0.048, 0.0, -0.025]],
            "force_n": 3.0,
            "release_m": 0.0145,
            "clear_m": 0.015,
            "source": "assumption: the spring-steel sleeve clamps the can with about 10 N, "
            "steel on aluminium mu ~0.3, so 3 N of sliding friction along the slot until the "
            "can's inner end leaves the 15 mm sleeve (14.5 mm of travel)",
        },
    },
    {
        "name": "B",
        "description": "Control board assembly, wide and flat with fragile plastic edges; "
        "lift out of its clips",
        "build": component_b,
        "mass": 0.18,
        "material": "FR4 board on ABS carrier",
        "position": (0.140, -0.128, 0.0880 + 0.0400 + 0.0005),
        "extraction_direction": [0.0, 0.0, 1.0],
        # The two edge clips grip the carrier at its lower edge (object frame z = -0.028).
        "retention": {
            "kind": "clip",
            "points": [[-0.041, -0.004, -0.028], [0.041, -0.004, -0.028]],
            "force_n": 12.0,
            "release_m": 0.0015,
            "clear_m": 0.025,
            "source": "assumption: two ABS snap clips break out at about 6 N each (12 N in "
            "all) after a 1.5 mm detent; the board leaves the 25 mm clip plates after 25 mm",
        },
    },
    {
        "name": "C",
        "description": "HV transformer, heavy and box-like, deep in the housing; "
        "lift out through the opening",
        "build": component_c,
        "mass": 2.40,
        "material": "laminated steel core, copper windings",
        "position": (0.140, 0.030, 0.0310 + 0.029 + 0.0005),
        "extraction_direction": [0.0, 0.0, 1.0],
        "retention": {
            "kind": "resting",
            "points": [],
            "force_n": 0.0,
            "release_m": 0.0,
            "clear_m": 0.005,
            "source": "its bolts removed, C rests on its two posts: gravity and contact only; "
            "5 mm lifts its flange off them",
        },
    },
)


def build(out_dir: Path) -> Path:
    """Write the component meshes (STL, metres) and microwave.yaml to `out_dir`; return its path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    components: list[dict[str, Any]] = []
    for spec in COMPONENTS:
        mesh = spec["build"]()
        mesh_file = f"component_{spec['name']}.stl"
        mesh.export(out_dir / mesh_file)
        com = (
            mesh.center_mass
            if spec["name"] != "C"
            else mesh.center_mass + np.array([0.0, 0.0, -0.004])
        )
        components.append(
            {
                "name": spec["name"],
                "description": spec["description"],
                "mesh": mesh_file,
                "mass": spec["mass"],
                "material": spec["material"],
                "com": [round(float(v), 6) for v in com],
                "pose": {
                    "position": [round(v, 6) for v in spec["position"]],
                    "wxyz": [1.0, 0.0, 0.0, 0.0],
                },
                "extraction_direction": spec["extraction_direction"],
                "retention": spec["retention"],
            }
        )
    document = {
        "schema": APPLIANCE_SCHEMA,
        "version": APPLIANCE_VERSION,
        "name": "microwave",
        "description": "Countertop microwave, 520 x 380 x 300 mm, "
        "U-cover removed over the electronics bay",
        "housing": {"panels": housing_panels()},
        "components": components,
    }
    path = out_dir / "microwave.yaml"
    header = (
        "# Generated by `python -m sim.microwave_builder`; "
        "see sim/microwave_builder.py. Units: m, kg.\n"
    )
    path.write_text(header + yaml.safe_dump(document, sort_keys=False))
    return path


if __name__ == "__main__":
    target = (
        Path(sys.argv[1])
        if len(sys.argv) > 1
        else Path(__file__).resolve().parents[1] / "assets" / "appliances" / "microwave"
    )
    build(target)
