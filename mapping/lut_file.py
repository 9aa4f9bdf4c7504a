"""Versioned JSON file of the finger lookup tables: `load(path)` with field-named errors, `dump`.

Format (schema "atconsole.finger_lut", version 1), all angles in rad::

    {
      "schema": "atconsole.finger_lut",
      "version": 1,
      "hand_model": "dhand5st-sim-v1",
      "description": "free text (optional)",
      "fingers": {
        "thumb":  [{"pulse": 0, "posture": [0.0, 0.0, 0.0]}, ...],
        "index":  [...], "middle": [...], "ring": [...], "pinky": [...]
      },
      "thumb_yaw":  [{"pulse": 0, "abduction": 0.87}, ...],
      "thumb_roll": [{"pulse": 0, "rotation": 0.0}, ...]
    }

`posture` is the glove's theta_h row of that finger (flexion of joints 1..3); `abduction` and
`rotation` are GloveFrame.thumb_abduction and GloveFrame.thumb_rotation (mapping/finger_lut.py).
Pulses are integers within the actuator ranges of sim/hand_spec.py, distinct per table; every
table has at least 2 entries.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

from mapping.finger_lut import FLEX_ACTUATORS, FingerLookup, LutError, PostureTable
from sim.hand_spec import FINGER_NAMES

logger = logging.getLogger(__name__)

SCHEMA = "atconsole.finger_lut"
VERSION = 1
THUMB_KEYS: dict[str, str] = {"thumb_yaw": "abduction", "thumb_roll": "rotation"}
_TOP_KEYS = {"schema", "version", "hand_model", "description", "fingers", *THUMB_KEYS}


class LutFileError(LutError):
    """A lookup-table file is unreadable, malformed or of an unsupported schema/version."""


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise LutFileError(f"{where} must be a number (rad), got {value!r}")
    if not math.isfinite(value):
        raise LutFileError(f"{where} must be finite, got {value!r}")
    return float(value)


def _entries(
    raw: Any, where: str, posture_key: str, dim: int | None
) -> tuple[list[int], list[float] | list[list[float]]]:
    """Pulses and postures of `raw`: one number per entry if `dim` is None, else `dim` each."""
    if not isinstance(raw, list):
        raise LutFileError(f"{where} must be a list of entries, got {type(raw).__name__}")
    pulses: list[int] = []
    numbers: list[float] = []  # dim None: one angle per entry
    vectors: list[list[float]] = []  # else: dim angles per entry
    for k, entry in enumerate(raw):
        at = f"{where}[{k}]"
        if not isinstance(entry, dict) or set(entry) != {"pulse", posture_key}:
            keys = sorted(entry) if isinstance(entry, dict) else type(entry).__name__
            raise LutFileError(f"{at} must be an object with keys pulse, {posture_key}; got {keys}")
        pulse = entry["pulse"]
        if isinstance(pulse, bool) or not isinstance(pulse, int):
            raise LutFileError(f"{at}.pulse must be an integer, got {pulse!r}")
        value = entry[posture_key]
        if dim is None:
            numbers.append(_number(value, f"{at}.{posture_key}"))
        else:
            if not isinstance(value, list) or len(value) != dim:
                raise LutFileError(f"{at}.{posture_key} must be a list of {dim} numbers (rad)")
            vectors.append([_number(v, f"{at}.{posture_key}[{j}]") for j, v in enumerate(value)])
        pulses.append(pulse)
    return pulses, numbers if dim is None else vectors


def _table(actuator: str, raw: Any, where: str, posture_key: str, dim: int | None) -> PostureTable:
    pulses, postures = _entries(raw, where, posture_key, dim)
    try:
        return PostureTable.from_entries(actuator, pulses, postures)
    except LutError as e:
        detail = str(e).split(": ", 1)[-1]
        raise LutFileError(f"{where}: {detail}") from e


def from_dict(data: Any, source: str = "<dict>") -> FingerLookup:
    """FingerLookup from a parsed file; LutFileError naming `source` and the bad field."""
    try:
        return _from_dict(data)
    except LutFileError as e:
        raise LutFileError(f"{source}: {e}") from e


def _from_dict(data: Any) -> FingerLookup:
    if not isinstance(data, dict):
        raise LutFileError(f"top level must be a JSON object, got {type(data).__name__}")
    if data.get("schema") != SCHEMA:
        raise LutFileError(f"schema must be {SCHEMA!r}, got {data.get('schema')!r}")
    if data.get("version") != VERSION:
        raise LutFileError(f"version {data.get('version')!r} is not supported (accepted: 1)")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise LutFileError(f"unknown keys {unknown}; accepted: {sorted(_TOP_KEYS)}")
    missing = sorted({"hand_model", "fingers", *THUMB_KEYS} - set(data))
    if missing:
        raise LutFileError(f"missing keys {missing}")
    if not isinstance(data["hand_model"], str):
        raise LutFileError(f"hand_model must be a string, got {data['hand_model']!r}")
    if not isinstance(data.get("description", ""), str):
        raise LutFileError("description must be a string")
    fingers = data["fingers"]
    if not isinstance(fingers, dict) or set(fingers) != set(FINGER_NAMES):
        got = sorted(fingers) if isinstance(fingers, dict) else type(fingers).__name__
        raise LutFileError(f"fingers must have exactly the keys {list(FINGER_NAMES)}, got {got}")
    tables = [
        _table(act, fingers[name], f"fingers.{name}", "posture", 3)
        for name, act in zip(FINGER_NAMES, FLEX_ACTUATORS, strict=True)
    ]
    tables += [_table(act, data[act], act, key, None) for act, key in THUMB_KEYS.items()]
    return FingerLookup(tuple(tables), hand_model=data["hand_model"])


def to_dict(lut: FingerLookup, description: str = "") -> dict[str, Any]:
    """The file content of `lut` as a JSON-ready dict."""
    fingers = {
        name: [
            {"pulse": int(p), "posture": [float(v) for v in q]}
            for p, q in zip(lut.table(act).pulses, lut.table(act).postures, strict=True)
        ]
        for name, act in zip(FINGER_NAMES, FLEX_ACTUATORS, strict=True)
    }
    data: dict[str, Any] = {
        "schema": SCHEMA,
        "version": VERSION,
        "hand_model": lut.hand_model,
        "description": description,
        "fingers": fingers,
    }
    for act, key in THUMB_KEYS.items():
        t = lut.table(act)
        data[act] = [
            {"pulse": int(p), key: float(q[0])} for p, q in zip(t.pulses, t.postures, strict=True)
        ]
    return data


def dumps(lut: FingerLookup, description: str = "") -> str:
    """The file text of `lut`: one entry per line, deterministic, trailing newline."""
    data = to_dict(lut, description)
    lines = ["{"]
    head = ("schema", "version", "hand_model", "description")
    lines += [f"  {json.dumps(k)}: {json.dumps(data[k])}," for k in head]

    def block(entries: list[dict[str, Any]], indent: str) -> str:
        rows = [indent + "  " + json.dumps(e) for e in entries]
        return "[\n" + ",\n".join(rows) + "\n" + indent + "]"

    finger_blocks = [f'    "{n}": {block(data["fingers"][n], "    ")}' for n in FINGER_NAMES]
    lines.append('  "fingers": {\n' + ",\n".join(finger_blocks) + "\n  },")
    thumb = [f"  {json.dumps(act)}: {block(data[act], '  ')}" for act in THUMB_KEYS]
    lines.append(",\n".join(thumb))
    lines.append("}")
    return "\n".join(lines) + "\n"


def dump(lut: FingerLookup, path: str | Path, description: str = "") -> None:
    """Write `lut` to `path` (UTF-8 JSON, schema/version as above)."""
    Path(path).write_text(dumps(lut, description), encoding="utf-8")
    logger.info("wrote finger lookup tables to %s", path)


def load(path: str | Path) -> FingerLookup:
    """Read and validate a lookup-table file; LutFileError naming the file and the bad field."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as e:
        raise LutFileError(f"{path}: cannot read lookup-table file ({e.strerror})") from e
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise LutFileError(f"{path}: not valid JSON ({e.msg} at line {e.lineno})") from e
    lut = from_dict(data, str(path))
    logger.info("loaded finger lookup tables from %s (%s)", path, lut.hand_model)
    return lut
