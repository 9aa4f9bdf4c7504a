"""Parses an untrusted mesh file in a child process with CPU-time and memory limits.

`probe_mesh(path, units, ...)` runs `python -m server.mesh_probe` under RLIMIT_AS / RLIMIT_CPU and
a wall-clock timeout; the child validates with sim.component_mesh and prints a JSON summary or
an error. A crash, a hang or a memory blow-up of the parser costs the child, never the server.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path


class MeshProbeError(ValueError):
    """The uploaded mesh was refused; the message says what is wrong and what is accepted."""


@dataclass(frozen=True)
class MeshSummary:
    """What the child found: counts, extents (m), closed volume, COM (m, object frame)."""

    vertices: int
    faces: int
    extents: tuple[float, float, float]
    bounds_min: tuple[float, float, float]
    bounds_max: tuple[float, float, float]
    is_volume: bool
    com: tuple[float, float, float]


def probe_mesh(
    path: Path, units: str, timeout_s: float = 30.0, memory_mb: int = 1024
) -> MeshSummary:
    """Parse and validate `path` in a limited child process; raise MeshProbeError on refusal."""

    def limit() -> None:  # runs in the child before exec
        memory = memory_mb * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
        cpu = int(timeout_s) + 1
        resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu))

    try:
        done = subprocess.run(
            [sys.executable, "-m", "server.mesh_probe", str(path), units],
            capture_output=True,
            text=True,
            timeout=timeout_s,
            preexec_fn=limit,
            check=False,
        )
    except subprocess.TimeoutExpired as e:
        raise MeshProbeError(
            f"parsing the mesh took longer than {timeout_s:.0f} s; simplify it"
        ) from e
    lines = done.stdout.strip().splitlines()
    if done.returncode != 0 or not lines:
        reason = (
            "ran out of memory" if "MemoryError" in done.stderr else f"exit code {done.returncode}"
        )
        raise MeshProbeError(
            f"the mesh parser failed ({reason}); "
            f"limit {memory_mb} MB and {timeout_s:.0f} s per file"
        )
    result = json.loads(lines[-1])
    if "error" in result:
        raise MeshProbeError(result["error"])
    return MeshSummary(
        vertices=result["vertices"],
        faces=result["faces"],
        extents=tuple(result["extents"]),
        bounds_min=tuple(result["bounds_min"]),
        bounds_max=tuple(result["bounds_max"]),
        is_volume=result["is_volume"],
        com=tuple(result["com"]),
    )


def _child(path: str, units: str) -> None:
    from sim.component_mesh import load_component_mesh, mesh_center_of_mass
    from sim.errors import MeshError

    try:
        mesh = load_component_mesh(path, units)
    except MeshError as e:
        print(json.dumps({"error": str(e)}))  # noqa: T201 (the child's only output channel)
        return
    print(  # noqa: T201
        json.dumps(
            {
                "vertices": len(mesh.vertices),
                "faces": len(mesh.faces),
                "extents": [float(v) for v in mesh.extents],
                "bounds_min": [float(v) for v in mesh.bounds[0]],
                "bounds_max": [float(v) for v in mesh.bounds[1]],
                "is_volume": bool(mesh.is_volume),
                "com": [float(v) for v in mesh_center_of_mass(mesh)],
            }
        )
    )


if __name__ == "__main__":
    _child(sys.argv[1], sys.argv[2])
