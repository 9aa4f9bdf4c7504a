"""Stores and AT sets the tests, benchmarks and scripts start from: a seeded random AT set, the
shipped appliance stored with given sets, and the default cell's generated sets."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from assets import asset_path
from server.storage import Store
from sim import at_file
from sim.affordance_template import (
    QUALITY_LEVELS,
    AffordanceTemplate,
    Approach,
    ATSet,
    GenerationStats,
    ValidationStats,
)
from sim.at_selection import d_h_color, quality_level
from sim.hand_spec import ACTUATORS, ALL_JOINT_NAMES, HAND_MODEL_ID
from sim.transforms import se3_from_wxyz_position
from sim.validation_types import GRAVITY_DIRECTIONS, GraspValidation

MICROWAVE = asset_path("appliances", "microwave", "microwave.yaml")
DEFAULT_CELL_ATS = Path(__file__).resolve().parents[1] / "data" / "default_cell_ats.json"


def component_id(store: Store, name: str) -> int:
    return next(c.id for c in store.list_components() if c.name == name)


def sample_at_set(component: str = "C", count: int = 5, seed: int = 0) -> ATSet:
    """A valid AT set with random (seeded) contents; d_h rising with rank."""
    rng = np.random.default_rng(seed)
    templates = []
    for k in range(count):
        wxyz = rng.normal(size=4)
        pose = se3_from_wxyz_position(wxyz / np.linalg.norm(wxyz), rng.normal(size=3) * 0.1)
        normalized = k / max(count - 1, 1)
        templates.append(
            AffordanceTemplate(
                id=f"{component}-{k * 7:06d}",
                trial_index=k * 7,
                object_T_palm=pose,
                actuation=tuple(int(rng.integers(a.pulse_min, a.pulse_max + 1)) for a in ACTUATORS),
                joint_positions={name: float(rng.uniform(-1, 1)) for name in ALL_JOINT_NAMES},
                points=rng.normal(size=(8, 3)) * 0.05,
                contact_links=("index_distal", "thumb_distal"),
                surrounding_links=("palm",),
                caging=True,
                d_h=0.01 + 0.002 * k,
                d_h_normalized=normalized,
                color=d_h_color(normalized),
                quality=quality_level(normalized),
                target_joint_positions={n: float(rng.uniform(-1, 1)) for n in ALL_JOINT_NAMES},
                contact_actuation=tuple(int(rng.integers(0, a.pulse_max + 1)) for a in ACTUATORS),
                fingers_without_contact=("pinky",),
                approach=Approach(pose, (0, 0, 0, 0, 0, 700, 700), 0.05),
                validation=GraspValidation(
                    holds={d: bool(rng.random() < 0.5) for d in GRAVITY_DIRECTIONS},
                    translation_m={d: float(rng.uniform(0, 0.05)) for d in GRAVITY_DIRECTIONS},
                    rotation_rad={d: float(rng.uniform(0, 0.5)) for d in GRAVITY_DIRECTIONS},
                    extracted=bool(k % 2 == 0), extraction_translation_m=0.01,
                    extraction_rotation_rad=0.05, extraction_travel_m=0.095,
                ),
            )
        )  # fmt: skip
    stats = GenerationStats(
        samples_drawn=60, rejected_precheck={"palm_collision": 10}, trials_run=50,
        caging_trials=9, wall_time_s=1.25, region_time_s=0.5, time_to_first_caging_s=0.75,
        region_candidates=400, region_entries=120, max_penetration_m=0.0005, workers=1,
        validation=ValidationStats(
            candidates=9, extracted=4, time_s=2.0, spearman_d_h_robustness=-0.3,
            table_i={q: {"attempts": 3, "extracted": 1} for q in QUALITY_LEVELS},
            verdict="BELOW target: sample",
        ),
    )  # fmt: skip
    return ATSet(
        component=component,
        appliance="microwave",
        hand_model=HAND_MODEL_ID,
        com_object=np.array([0.0, 0.0, -0.006316]),
        mesh_sha256="ab" * 32,
        seed=seed,
        templates=tuple(templates),
        stats=stats,
        parameters={"trials": 50, "keep": count},
    )


def seed_store(data_dir: Path, at_sets: Iterable[ATSet], database_url: str = "") -> None:
    """Store the shipped appliance and `at_sets` (sets of its parts) in the database
    (`database_url`, "" = the data dir's SQLite): a console started on it has those ATs and
    runs no generation job for them."""
    store = Store(database_url or f"sqlite:///{data_dir / 'atconsole.db'}", data_dir)
    try:
        store.add_appliance_from_file(MICROWAVE)
        for at_set in at_sets:
            store.save_at_set(component_id(store, at_set.component), None, at_set)
    finally:
        store.close()


def seed_default_cell_ats(data_dir: Path) -> None:
    """Store the shipped appliance and the AT sets the console generates for it in the default
    cell (tests/data/default_cell_ats.json: full-size runs), so a console started on `data_dir`
    has them instead of running its generation jobs."""
    seed_store(data_dir, at_file.load(DEFAULT_CELL_ATS))
