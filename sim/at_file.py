"""The AT file: AT sets to and from JSON (docs/at_file_format.md), validated on the way in."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from sim.affordance_template import (
    QUALITY_LEVELS,
    AffordanceTemplate,
    Approach,
    ATSet,
    GenerationStats,
    ValidationStats,
)
from sim.at_reader import FieldReader
from sim.errors import ATFileError
from sim.hand_spec import ACTUATORS, ALL_JOINT_NAMES, FINGER_NAMES
from sim.transforms import is_rigid_transform
from sim.validation_types import GRAVITY_DIRECTIONS, GraspValidation

AT_FILE_SCHEMA = "atconsole.at_file"
AT_FILE_VERSION = 3
# Still read: version 2 files (validated with position-controlled fingers, before the tendon
# drives, the fixture, the margin and the perturbed runs) load with those fields absent (None).
_READABLE_VERSIONS = (2, 3)
_OLD_VERSIONS = {
    1: "version 1 files predate contact-true closing and dynamic validation: their grasps were "
    "never shown to hold; regenerate them with `atconsole generate`"
}


def _r(value: float) -> float:
    return round(float(value), 9)


def validation_to_dict(v: GraspValidation) -> dict[str, Any]:
    return {
        "holds": dict(v.holds),
        "translation_m": {k: _r(x) for k, x in v.translation_m.items()},
        "rotation_rad": {k: _r(x) for k, x in v.rotation_rad.items()},
        "directions_held": v.directions_held,
        "extracted": v.extracted,
        "extraction_translation_m": _r(v.extraction_translation_m),
        "extraction_rotation_rad": _r(v.extraction_rotation_rad),
        "extraction_travel_m": _r(v.extraction_travel_m),
        "settle_translation_m": _r(v.settle_translation_m),
        "settle_rotation_rad": _r(v.settle_rotation_rad),
        "extraction_margin_n": None if v.extraction_margin_n is None else _r(v.extraction_margin_n),
        "robustness_pass_rate": None
        if v.robustness_pass_rate is None
        else _r(v.robustness_pass_rate),
        "robustness_runs": v.robustness_runs,
    }


def template_to_dict(at: AffordanceTemplate) -> dict[str, Any]:
    return {
        "id": at.id,
        "trial_index": at.trial_index,
        "object_T_palm": np.round(at.object_T_palm, 9).tolist(),
        "actuation": list(at.actuation),
        "contact_actuation": list(at.contact_actuation),
        "joint_positions": {k: _r(v) for k, v in at.joint_positions.items()},
        "target_joint_positions": {k: _r(v) for k, v in at.target_joint_positions.items()},
        "points": np.round(at.points, 9).tolist(),
        "contact_links": list(at.contact_links),
        "surrounding_links": list(at.surrounding_links),
        "fingers_without_contact": list(at.fingers_without_contact),
        "caging": at.caging,
        "d_h": _r(at.d_h),
        "d_h_normalized": _r(at.d_h_normalized),
        "color": list(at.color),
        "quality": at.quality,
        "approach": {
            "object_T_pregrasp": np.round(at.approach.object_T_pregrasp, 9).tolist(),
            "preshape_actuation": list(at.approach.preshape_actuation),
            "standoff_m": _r(at.approach.standoff_m),
        },
        "validation": validation_to_dict(at.validation),
        "robustness": _r(at.robustness),
    }


def stats_to_dict(stats: GenerationStats) -> dict[str, Any]:
    v = stats.validation
    return {
        "samples_drawn": stats.samples_drawn,
        "rejected_precheck": dict(stats.rejected_precheck),
        "trials_run": stats.trials_run,
        "caging_trials": stats.caging_trials,
        "wall_time_s": round(stats.wall_time_s, 4),
        "region_time_s": round(stats.region_time_s, 4),
        "time_to_first_caging_s": None
        if stats.time_to_first_caging_s is None
        else round(stats.time_to_first_caging_s, 4),
        "region_candidates": stats.region_candidates,
        "region_entries": stats.region_entries,
        "max_penetration_m": _r(stats.max_penetration_m),
        "workers": stats.workers,
        "validation": {
            "candidates": v.candidates,
            "extracted": v.extracted,
            "time_s": round(v.time_s, 4),
            "spearman_d_h_robustness": None
            if v.spearman_d_h_robustness is None
            else round(v.spearman_d_h_robustness, 6),
            "table_i": {level: dict(row) for level, row in v.table_i.items()},
            "verdict": v.verdict,
            "grip_needed_n": None if v.grip_needed_n is None else _r(v.grip_needed_n),
            "grip_available_n": None if v.grip_available_n is None else _r(v.grip_available_n),
        },
        "sampling": stats.sampling,
    }


def set_to_dict(at_set: ATSet) -> dict[str, Any]:
    return {
        "component": at_set.component,
        "appliance": at_set.appliance,
        "hand_model": at_set.hand_model,
        "com_object": np.round(at_set.com_object, 9).tolist(),
        "mesh_sha256": at_set.mesh_sha256,
        "seed": at_set.seed,
        "parameters": at_set.parameters,
        "stats": stats_to_dict(at_set.stats),
        "ats": [template_to_dict(t) for t in at_set.templates],
        "not_holding": [template_to_dict(t) for t in at_set.not_holding],
    }


def dump(sets: list[ATSet], path: str | Path) -> None:
    """Write AT sets to a JSON file (docs/at_file_format.md), atomically."""
    document = {
        "schema": AT_FILE_SCHEMA,
        "version": AT_FILE_VERSION,
        "sets": [set_to_dict(s) for s in sets],
    }
    path = Path(path)
    partial = path.with_name(path.name + ".partial")  # replaced in one step: never half a file
    partial.write_text(json.dumps(document, indent=1) + "\n")
    os.replace(partial, path)


# --- reading -------------------------------------------------------------------------------
def _pulses(r: FieldReader, key: str) -> tuple[int, ...]:
    values = r.get(key, list)
    if len(values) != len(ACTUATORS) or not all(
        isinstance(v, int) and not isinstance(v, bool) for v in values
    ):
        raise ATFileError(
            f"{r.where}.{key}: expected {len(ACTUATORS)} integer pulses (eq. 3 order)"
        )
    for value, actuator in zip(values, ACTUATORS, strict=True):
        if not actuator.pulse_min <= value <= actuator.pulse_max:
            raise ATFileError(
                f"{r.where}.{key}: {actuator.name} pulse {value} outside "
                f"[{actuator.pulse_min}, {actuator.pulse_max}]"
            )
    return tuple(values)


def _joints(r: FieldReader, key: str) -> dict[str, float]:
    joints = r.child(key)
    if set(joints.data) != set(ALL_JOINT_NAMES):
        raise ATFileError(f"{joints.where}: expected the joints {list(ALL_JOINT_NAMES)}")
    return {name: joints.number(name, -2 * math.pi, 2 * math.pi) for name in ALL_JOINT_NAMES}


def _pose(r: FieldReader, key: str) -> np.ndarray:
    pose = r.array(key, (4, 4))
    if not is_rigid_transform(pose, atol=1e-5):
        raise ATFileError(f"{r.where}.{key}: not a rigid transform")
    return pose


def _per_direction(r: FieldReader, key: str, kind: type) -> dict[str, Any]:
    values = r.child(key)
    if set(values.data) != set(GRAVITY_DIRECTIONS):
        raise ATFileError(f"{values.where}: expected the directions {list(GRAVITY_DIRECTIONS)}")
    if kind is bool:
        return {d: values.get(d, bool) for d in GRAVITY_DIRECTIONS}
    return {d: values.number(d, 0.0) for d in GRAVITY_DIRECTIONS}


def validation_from_dict(r: FieldReader) -> GraspValidation:
    return GraspValidation(
        holds=_per_direction(r, "holds", bool),
        translation_m=_per_direction(r, "translation_m", float),
        rotation_rad=_per_direction(r, "rotation_rad", float),
        extracted=r.get("extracted", bool),
        extraction_translation_m=r.number("extraction_translation_m", 0.0),
        extraction_rotation_rad=r.number("extraction_rotation_rad", 0.0),
        extraction_travel_m=r.number("extraction_travel_m"),
        settle_translation_m=r.number("settle_translation_m", 0.0),
        settle_rotation_rad=r.number("settle_rotation_rad", 0.0),
        extraction_margin_n=r.optional_number("extraction_margin_n", 0.0),
        robustness_pass_rate=r.optional_number("robustness_pass_rate", 0.0, 1.0),
        robustness_runs=int(r.optional_number("robustness_runs", 0) or 0),
    )


def template_from_dict(data: Any, where: str) -> AffordanceTemplate:
    r = FieldReader(data, where)
    quality = r.get("quality", str)
    if quality not in QUALITY_LEVELS:
        raise ATFileError(f"{where}.quality: {quality!r} is not one of {QUALITY_LEVELS}")
    color = r.array("color", (3,))
    if np.any((color < 0) | (color > 1)):
        raise ATFileError(f"{where}.color: components must be in [0, 1]")
    approach = r.child("approach")
    validation = validation_from_dict(r.child("validation"))
    robustness = r.number("robustness", 0.0, 1.0)
    if abs(robustness - validation.robustness) > 1e-6:
        raise ATFileError(f"{where}.robustness: {robustness} does not match its validation")
    return AffordanceTemplate(
        id=r.get("id", str),
        trial_index=int(r.number("trial_index", 0)),
        object_T_palm=_pose(r, "object_T_palm"),
        actuation=_pulses(r, "actuation"),
        joint_positions=_joints(r, "joint_positions"),
        points=r.array("points", (None, 3)),
        contact_links=r.strings("contact_links"),
        surrounding_links=r.strings("surrounding_links"),
        caging=r.get("caging", bool),
        d_h=r.number("d_h", 0.0),
        d_h_normalized=r.number("d_h_normalized", 0.0, 1.0),
        color=(float(color[0]), float(color[1]), float(color[2])),
        quality=quality,
        target_joint_positions=_joints(r, "target_joint_positions"),
        contact_actuation=_pulses(r, "contact_actuation"),
        fingers_without_contact=r.strings("fingers_without_contact", FINGER_NAMES),
        approach=Approach(
            object_T_pregrasp=_pose(approach, "object_T_pregrasp"),
            preshape_actuation=_pulses(approach, "preshape_actuation"),
            standoff_m=approach.number("standoff_m", 0.0, 1.0),
        ),
        validation=validation,
    )


def _validation_stats(r: FieldReader) -> ValidationStats:
    table = r.child("table_i")
    rows = {}
    for level in QUALITY_LEVELS:
        row = table.child(level)
        rows[level] = {
            "attempts": int(row.number("attempts", 0)),
            "extracted": int(row.number("extracted", 0)),
        }
    return ValidationStats(
        candidates=int(r.number("candidates", 0)),
        extracted=int(r.number("extracted", 0)),
        time_s=r.number("time_s", 0.0),
        spearman_d_h_robustness=r.optional_number("spearman_d_h_robustness", -1.0, 1.0),
        table_i=rows,
        verdict=r.get("verdict", str),
        grip_needed_n=r.optional_number("grip_needed_n", 0.0),
        grip_available_n=r.optional_number("grip_available_n", 0.0),
    )


def stats_from_dict(s: FieldReader) -> GenerationStats:
    rejected = s.get("rejected_precheck", dict)
    first = s.get("time_to_first_caging_s", (int, float), optional=True)
    return GenerationStats(
        samples_drawn=int(s.number("samples_drawn", 0)),
        rejected_precheck={str(k): int(v) for k, v in rejected.items()},
        trials_run=int(s.number("trials_run", 0)),
        caging_trials=int(s.number("caging_trials", 0)),
        wall_time_s=s.number("wall_time_s", 0.0),
        region_time_s=s.number("region_time_s", 0.0),
        time_to_first_caging_s=None if first is None else float(first),
        region_candidates=int(s.number("region_candidates", 0)),
        region_entries=int(s.number("region_entries", 0)),
        max_penetration_m=s.number("max_penetration_m", 0.0),
        workers=int(s.number("workers", 1)),
        validation=_validation_stats(s.child("validation")),
        sampling=s.get("sampling", dict, optional=True) or {},
    )


def set_from_dict(data: Any, where: str = "set") -> ATSet:
    r = FieldReader(data, where)
    templates = tuple(
        template_from_dict(t, f"{where}.ats[{i}]") for i, t in enumerate(r.get("ats", list))
    )
    ids = [t.id for t in templates]
    if len(set(ids)) != len(ids):
        raise ATFileError(f"{where}.ats: duplicate AT ids")
    not_holding = tuple(
        template_from_dict(t, f"{where}.not_holding[{i}]")
        for i, t in enumerate(r.get("not_holding", list, optional=True) or [])
    )
    if any(t.validation.extracted for t in not_holding):
        raise ATFileError(f"{where}.not_holding: a grasp listed there extracted the part")
    return ATSet(
        component=r.get("component", str),
        appliance=r.get("appliance", str, optional=True),
        hand_model=r.get("hand_model", str),
        com_object=r.array("com_object", (3,)),
        mesh_sha256=r.get("mesh_sha256", str),
        seed=int(r.number("seed", 0)),
        templates=templates,
        stats=stats_from_dict(r.child("stats")),
        parameters=r.get("parameters", dict, optional=True) or {},
        not_holding=not_holding,
    )


def load(path: str | Path) -> list[ATSet]:
    """Read and validate an AT file; raises ATFileError saying what is wrong and where."""
    path = Path(path)
    try:
        document = json.loads(path.read_text())
    except OSError as e:
        raise ATFileError(f"cannot read AT file {path}: {e}") from e
    except json.JSONDecodeError as e:
        raise ATFileError(f"{path} is not valid JSON: {e}") from e
    r = FieldReader(document, path.name)
    if r.get("schema", str) != AT_FILE_SCHEMA:
        raise ATFileError(f"{path.name}: schema must be {AT_FILE_SCHEMA!r}")
    version = r.get("version", int)
    if version in _OLD_VERSIONS:
        raise ATFileError(f"{path.name}: unsupported version {version}: {_OLD_VERSIONS[version]}")
    if version not in _READABLE_VERSIONS:
        raise ATFileError(
            f"{path.name}: unsupported version {version} (accepted: {list(_READABLE_VERSIONS)})"
        )
    return [set_from_dict(s, f"{path.name}: sets[{i}]") for i, s in enumerate(r.get("sets", list))]
