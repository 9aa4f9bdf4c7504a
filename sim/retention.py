"""How a part is held in its fixture (declared per component in the appliance YAML) and its
reading; the validation applies it where it acts (sim/validation_world.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from sim.errors import AssetError

RETENTION_KINDS = ("sleeve_friction", "clip", "resting")


@dataclass(frozen=True)
class Retention:
    """A part's retention.

    - `kind` "sleeve_friction": a friction force `force_n` (N) opposes the part's sliding along
      the extraction direction while it is still engaged, i.e. for its first `release_m` of
      travel; "clip": the clips resist being pulled out like a stiff spring up to the break-out
      force `force_n`, reached after `release_m` of travel, and then let go; "resting": nothing
      but its supports (gravity and contact).
    - `points_object` (K, 3) m, object frame: where it acts (the force is shared among them, so
      a pull off their centre turns the part).
    - `clear_m`: the part's travel along the extraction direction after which it is out of its
      fixture; `source`: the figures' source, or the assumption they are.
    """

    kind: str
    points_object: tuple[tuple[float, float, float], ...]
    force_n: float
    release_m: float
    clear_m: float
    source: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "points": [list(p) for p in self.points_object],
            "force_n": self.force_n,
            "release_m": self.release_m,
            "clear_m": self.clear_m,
            "source": self.source,
        }


def _number(data: dict[str, Any], key: str, where: str) -> float:
    value = data.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise AssetError(f"{where}: retention.{key} must be a finite number, got {value!r}")
    if value < 0:
        raise AssetError(f"{where}: retention.{key} must be >= 0, got {value}")
    return float(value)


def retention_from_dict(data: Any, where: str) -> Retention:
    """A component's `retention` mapping; AssetError saying what is wrong."""
    if not isinstance(data, dict):
        raise AssetError(f"{where}: retention must be a mapping")
    kind = data.get("kind")
    if kind not in RETENTION_KINDS:
        raise AssetError(f"{where}: retention.kind {kind!r} is not one of {RETENTION_KINDS}")
    points = data.get("points", [])
    if not isinstance(points, list) or not all(
        isinstance(p, list)
        and len(p) == 3
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in p)
        for p in points
    ):
        raise AssetError(f"{where}: retention.points must be a list of [x, y, z] (m, object frame)")
    source = data.get("source")
    if not isinstance(source, str) or not source.strip():
        raise AssetError(f"{where}: retention.source must give the figures' source or assumption")
    retention = Retention(
        kind=kind,
        points_object=tuple((float(p[0]), float(p[1]), float(p[2])) for p in points),
        force_n=_number(data, "force_n", where),
        release_m=_number(data, "release_m", where),
        clear_m=_number(data, "clear_m", where),
        source=source.strip(),
    )
    if kind != "resting" and (retention.force_n <= 0 or retention.release_m <= 0):
        raise AssetError(f"{where}: a {kind} retention needs force_n > 0 and release_m > 0")
    if kind != "resting" and not retention.points_object:
        raise AssetError(f"{where}: a {kind} retention needs the points where it acts")
    return retention
