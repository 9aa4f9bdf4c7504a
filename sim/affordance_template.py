"""Affordance Templates and AT sets as typed values; their JSON format is docs/at_file_format.md."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mapping.frames import is_rigid_transform
from sim.errors import ATFileError
from sim.hand_spec import ACTUATORS, ALL_JOINT_NAMES

AT_FILE_SCHEMA = "atconsole.at_file"
AT_FILE_VERSION = 1
QUALITY_LEVELS = ("High", "Medium", "Low")


@dataclass(frozen=True)
class AffordanceTemplate:
    """One representative enveloping grasp.

    `object_T_palm` 4x4 (object frame, m); `actuation` the 7 integer pulses of eq. (3);
    `joint_positions` rad by joint name; `points` (N, 3) m, object frame, the representative
    points P; `d_h` m (eq. 2); `d_h_normalized` in [0, 1] over its set; `color` RGB in [0, 1].
    """

    id: str
    trial_index: int
    object_T_palm: NDArray[np.float64]
    actuation: tuple[int, ...]
    joint_positions: dict[str, float]
    points: NDArray[np.float64]
    contact_links: tuple[str, ...]
    surrounding_links: tuple[str, ...]
    caging: bool
    d_h: float
    d_h_normalized: float
    color: tuple[float, float, float]
    quality: str


@dataclass(frozen=True)
class GenerationStats:
    """How a set was generated. Times in s, penetration in m."""

    samples_drawn: int
    rejected_precheck: dict[str, int]
    trials_run: int
    caging_trials: int
    wall_time_s: float
    region_time_s: float
    time_to_first_caging_s: float | None
    region_candidates: int
    region_entries: int
    max_penetration_m: float
    workers: int


@dataclass(frozen=True)
class ATSet:
    """The ATs of one component, with the data needed to place and judge them."""

    component: str
    appliance: str | None
    hand_model: str
    com_object: NDArray[np.float64]
    mesh_sha256: str
    seed: int
    templates: tuple[AffordanceTemplate, ...]
    stats: GenerationStats
    parameters: dict[str, Any] = field(default_factory=dict)


def _template_to_dict(at: AffordanceTemplate) -> dict[str, Any]:
    return {
        "id": at.id,
        "trial_index": at.trial_index,
        "object_T_palm": np.round(at.object_T_palm, 9).tolist(),
        "actuation": list(at.actuation),
        "joint_positions": {k: round(v, 9) for k, v in at.joint_positions.items()},
        "points": np.round(at.points, 9).tolist(),
        "contact_links": list(at.contact_links),
        "surrounding_links": list(at.surrounding_links),
        "caging": at.caging,
        "d_h": round(at.d_h, 9),
        "d_h_normalized": round(at.d_h_normalized, 9),
        "color": list(at.color),
        "quality": at.quality,
    }


def set_to_dict(at_set: ATSet) -> dict[str, Any]:
    stats = at_set.stats
    return {
        "component": at_set.component,
        "appliance": at_set.appliance,
        "hand_model": at_set.hand_model,
        "com_object": np.round(at_set.com_object, 9).tolist(),
        "mesh_sha256": at_set.mesh_sha256,
        "seed": at_set.seed,
        "parameters": at_set.parameters,
        "stats": {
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
            "max_penetration_m": round(stats.max_penetration_m, 9),
            "workers": stats.workers,
        },
        "ats": [_template_to_dict(t) for t in at_set.templates],
    }


def dump(sets: list[ATSet], path: str | Path) -> None:
    """Write AT sets to a JSON file (docs/at_file_format.md)."""
    document = {
        "schema": AT_FILE_SCHEMA,
        "version": AT_FILE_VERSION,
        "sets": [set_to_dict(s) for s in sets],
    }
    Path(path).write_text(json.dumps(document, indent=1) + "\n")


class _Reader:
    """Typed field access with errors that name the offending path."""

    def __init__(self, data: Any, where: str) -> None:
        if not isinstance(data, dict):
            raise ATFileError(f"{where}: expected an object, got {type(data).__name__}")
        self.data, self.where = data, where

    def get(self, key: str, kind: type | tuple[type, ...], optional: bool = False) -> Any:
        if key not in self.data:
            if optional:
                return None
            raise ATFileError(f"{self.where}: missing field {key!r}")
        value = self.data[key]
        if optional and value is None:
            return None
        if isinstance(value, bool) and kind in (int, float, (int, float)):
            raise ATFileError(f"{self.where}.{key}: expected a number, got a boolean")
        if not isinstance(value, kind):
            names = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
            raise ATFileError(f"{self.where}.{key}: expected {names}, got {type(value).__name__}")
        return value

    def number(self, key: str, low: float = -math.inf, high: float = math.inf) -> float:
        value = float(self.get(key, (int, float)))
        if not (math.isfinite(value) and low <= value <= high):
            raise ATFileError(
                f"{self.where}.{key}: {value} is not a finite number in [{low}, {high}]"
            )
        return value

    def array(self, key: str, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
        raw = self.get(key, list)
        try:
            value = np.asarray(raw, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ATFileError(f"{self.where}.{key}: not a numeric array") from e
        if value.size == 0 and shape[0] is None:
            value = value.reshape((0,) + tuple(s or 0 for s in shape[1:]))
        if value.ndim != len(shape) or any(
            s is not None and s != v for s, v in zip(shape, value.shape, strict=False)
        ):
            raise ATFileError(f"{self.where}.{key}: expected shape {shape}, got {value.shape}")
        if not np.all(np.isfinite(value)):
            raise ATFileError(f"{self.where}.{key}: contains NaN or inf")
        return value


def _template_from_dict(data: Any, where: str) -> AffordanceTemplate:
    r = _Reader(data, where)
    pose = r.array("object_T_palm", (4, 4))
    if not is_rigid_transform(pose, atol=1e-5):
        raise ATFileError(f"{where}.object_T_palm: not a rigid transform")
    actuation = r.get("actuation", list)
    if len(actuation) != len(ACTUATORS) or not all(
        isinstance(v, int) and not isinstance(v, bool) for v in actuation
    ):
        raise ATFileError(
            f"{where}.actuation: expected {len(ACTUATORS)} integer pulses (eq. 3 order)"
        )
    for value, actuator in zip(actuation, ACTUATORS, strict=False):
        if not actuator.pulse_min <= value <= actuator.pulse_max:
            raise ATFileError(
                f"{where}.actuation: {actuator.name} pulse {value} outside "
                f"[{actuator.pulse_min}, {actuator.pulse_max}]"
            )
    joints = r.get("joint_positions", dict)
    if set(joints) != set(ALL_JOINT_NAMES):
        raise ATFileError(f"{where}.joint_positions: expected the joints {list(ALL_JOINT_NAMES)}")
    joint_reader = _Reader(joints, f"{where}.joint_positions")
    quality = r.get("quality", str)
    if quality not in QUALITY_LEVELS:
        raise ATFileError(f"{where}.quality: {quality!r} is not one of {QUALITY_LEVELS}")
    color = r.array("color", (3,))
    if np.any((color < 0) | (color > 1)):
        raise ATFileError(f"{where}.color: components must be in [0, 1]")
    return AffordanceTemplate(
        id=r.get("id", str),
        trial_index=int(r.number("trial_index", 0)),
        object_T_palm=pose,
        actuation=tuple(actuation),
        joint_positions={
            name: joint_reader.number(name, -2 * math.pi, 2 * math.pi) for name in ALL_JOINT_NAMES
        },
        points=r.array("points", (None, 3)),
        contact_links=tuple(r.get("contact_links", list)),
        surrounding_links=tuple(r.get("surrounding_links", list)),
        caging=r.get("caging", bool),
        d_h=r.number("d_h", 0.0),
        d_h_normalized=r.number("d_h_normalized", 0.0, 1.0),
        color=(float(color[0]), float(color[1]), float(color[2])),
        quality=quality,
    )


def set_from_dict(data: Any, where: str = "set") -> ATSet:
    r = _Reader(data, where)
    s = _Reader(r.get("stats", dict), f"{where}.stats")
    rejected = s.get("rejected_precheck", dict)
    first = s.get("time_to_first_caging_s", (int, float), optional=True)
    stats = GenerationStats(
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
    )
    ats = r.get("ats", list)
    templates = tuple(_template_from_dict(t, f"{where}.ats[{i}]") for i, t in enumerate(ats))
    ids = [t.id for t in templates]
    if len(set(ids)) != len(ids):
        raise ATFileError(f"{where}.ats: duplicate AT ids")
    return ATSet(
        component=r.get("component", str),
        appliance=r.get("appliance", str, optional=True),
        hand_model=r.get("hand_model", str),
        com_object=r.array("com_object", (3,)),
        mesh_sha256=r.get("mesh_sha256", str),
        seed=int(r.number("seed", 0)),
        templates=templates,
        stats=stats,
        parameters=r.get("parameters", dict, optional=True) or {},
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
    r = _Reader(document, path.name)
    if r.get("schema", str) != AT_FILE_SCHEMA:
        raise ATFileError(f"{path.name}: schema must be {AT_FILE_SCHEMA!r}")
    version = r.get("version", int)
    if version != AT_FILE_VERSION:
        raise ATFileError(
            f"{path.name}: unsupported version {version} (accepted: {AT_FILE_VERSION})"
        )
    return [set_from_dict(s, f"{path.name}: sets[{i}]") for i, s in enumerate(r.get("sets", list))]
