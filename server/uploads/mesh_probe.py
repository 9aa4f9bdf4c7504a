"""Parses an untrusted mesh file in a child process with CPU-time and memory limits.

`probe_mesh(path, units, ...)` runs `python -m server.uploads.mesh_probe`; the child ties itself
to the server (SIGKILL when the server dies), imports its libraries, then limits itself: RLIMIT_CPU
to `cpu_s` more seconds of CPU and RLIMIT_AS to `memory_mb` more address space. It validates with
sim.component_mesh and prints a JSON summary or an error. A crash, a hang or a memory blow-up of
the parser costs the child, never the server. The refusing limits are CPU time and memory, so a
busy machine does not refuse a valid mesh; a wall-clock limit many times the CPU limit only
catches a child that is stuck without using CPU.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from server.errors import ServerError

WALL_FACTOR = 4.0
WALL_MIN_S = 120.0
_SINGLE_THREADED = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


class MeshProbeError(ServerError, ValueError):
    """The uploaded mesh was refused; the message says what is wrong and what is accepted."""


class MeshParserStalledError(MeshProbeError):
    """The parser neither finished nor used its CPU time: the machine is overloaded (retry)."""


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


def wall_limit_s(cpu_s: float) -> float:
    """The wall-clock backstop for a parse allowed `cpu_s` s of CPU."""
    return max(WALL_MIN_S, WALL_FACTOR * cpu_s)


def probe_mesh(
    path: Path,
    units: str,
    cpu_s: float = 30.0,
    memory_mb: int = 1024,
    display_name: str | None = None,
) -> MeshSummary:
    """Parse and validate `path` in a limited child process; raise MeshProbeError on refusal,
    naming the file `display_name` (default: its own name), or MeshParserStalledError when the
    parse ran out of wall time without using its CPU time."""
    command = [
        sys.executable, "-m", "server.uploads.mesh_probe", "--parent", str(os.getpid()),
        "--cpu-s", str(cpu_s), "--memory-mb", str(memory_mb),
        f"--name={display_name or path.name}", "--", str(path), units,
    ]  # fmt: skip
    wall = wall_limit_s(cpu_s)
    try:
        done = subprocess.run(
            command,
            capture_output=True,
            text=True,
            timeout=wall,
            env={**os.environ, **_SINGLE_THREADED},
            check=False,
        )
    except subprocess.TimeoutExpired as e:
        raise MeshParserStalledError(
            f"the mesh parser did not finish within {wall:.0f} s of wall time without reaching "
            f"its {cpu_s:g} s CPU limit: the server is overloaded; try again"
        ) from e
    lines = done.stdout.strip().splitlines()
    if done.returncode != 0 or not lines:
        raise MeshProbeError(_failure(done.returncode, done.stderr, cpu_s, memory_mb))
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


def _failure(code: int, stderr: str, cpu_s: float, memory_mb: int) -> str:
    if code == -signal.SIGXCPU:
        return f"parsing the mesh used more than {cpu_s:g} s of CPU time; simplify it"
    if "MemoryError" in stderr:
        return f"the mesh parser ran out of memory (limit {memory_mb} MB); simplify the mesh"
    if code < 0:
        name = signal.Signals(-code).name
        return f"the mesh parser was killed by {name} (limits: {memory_mb} MB, {cpu_s:g} s CPU)"
    return f"the mesh parser failed (exit code {code}); limits {memory_mb} MB and {cpu_s:g} s CPU"


def _limit_self(cpu_s: float, memory_mb: int) -> None:
    """From now on: `cpu_s` more s of CPU (SIGXCPU then), `memory_mb` more MB of address space."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    cpu = math.ceil(usage.ru_utime + usage.ru_stime + cpu_s)
    resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 2))
    with open("/proc/self/statm") as f:  # first field: address space in pages
        mapped = int(f.read().split()[0]) * resource.getpagesize()
    memory = mapped + memory_mb * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (memory, memory))


def _child(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="server.uploads.mesh_probe")
    parser.add_argument("--parent", type=int, required=True)
    parser.add_argument("--cpu-s", type=float, required=True)
    parser.add_argument("--memory-mb", type=int, required=True)
    parser.add_argument("--name", required=True)
    parser.add_argument("path")
    parser.add_argument("units")
    args = parser.parse_args(argv)

    from server.core.process_guard import die_with_parent

    die_with_parent(args.parent)
    from sim.component_mesh import load_component_mesh, mesh_center_of_mass
    from sim.errors import MeshError

    _limit_self(args.cpu_s, args.memory_mb)
    try:
        mesh = load_component_mesh(args.path, args.units, args.name)
        summary = {
            "vertices": len(mesh.vertices),
            "faces": len(mesh.faces),
            "extents": [float(v) for v in mesh.extents],
            "bounds_min": [float(v) for v in mesh.bounds[0]],
            "bounds_max": [float(v) for v in mesh.bounds[1]],
            "is_volume": bool(mesh.is_volume),
            "com": [float(v) for v in mesh_center_of_mass(mesh)],
        }
    except MeshError as e:
        summary = {"error": str(e)}
    except MemoryError:
        summary = {
            "error": f"the mesh needs more than the {args.memory_mb} MB the parser may use; "
            "simplify it"
        }
    print(json.dumps(summary))  # noqa: T201 (the child's only output channel)


if __name__ == "__main__":
    _child(sys.argv[1:])
