"""The inputs a generated AT set depends on, hashed: a set stored with this digest can stand in
for a fresh run as long as the digest of the current inputs is the same.

Hashed: the scene (`SceneSpec.key`: the part's mesh, pose, COM, mass, extraction direction, the
housing, the other parts and the wrist behind the hand), the hand URDF's bytes, every parameter
of the run that changes its result (trials, keep, candidates, seed, samples per trial, the trial,
region and validation configs; not the worker count or executor, which do not), the source of
every `sim` module the generation imports (found by reading their imports, so a change anywhere
in the pipeline counts), and the versions of the libraries whose numbers the run depends on.
"""

from __future__ import annotations

import ast
import hashlib
from dataclasses import asdict
from functools import cache
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sim.generation import GenerationConfig
    from sim.scene_spec import SceneSpec

_SIM = Path(__file__).resolve().parent
ROOT_MODULE = "sim.generation"
LIBRARIES = ("numpy", "scipy", "trimesh", "pybullet")


def _module_path(name: str) -> Path | None:
    if name == "sim":
        return _SIM / "__init__.py"
    if not name.startswith("sim."):
        return None
    path = _SIM.joinpath(*name.split(".")[1:]).with_suffix(".py")
    return path if path.is_file() else None


def _imported_sim_modules(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return {n for n in names if n == "sim" or n.startswith("sim.")}


@cache
def generator_sources(root: str = ROOT_MODULE) -> tuple[Path, ...]:
    """The source files of `root` and of every sim module it imports, directly or not
    (sorted)."""
    seen: set[Path] = set()
    stack = [root]
    while stack:
        path = _module_path(stack.pop())
        if path is None or path in seen:
            continue
        seen.add(path)
        stack.extend(_imported_sim_modules(path))
    return tuple(sorted(seen))


def _library_versions() -> str:
    versions = []
    for name in LIBRARIES:
        try:
            versions.append(f"{name}={metadata.version(name)}")
        except metadata.PackageNotFoundError:
            versions.append(f"{name}=absent")
    return ";".join(versions)


def code_digest() -> str:
    """SHA-256 of the generator's sources (paths relative to sim/ and contents) and libraries."""
    digest = hashlib.sha256(_library_versions().encode())
    for path in generator_sources():
        digest.update(str(path.relative_to(_SIM)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def parameters_text(config: GenerationConfig) -> str:
    """The run's parameters that change its result, as canonical text."""
    fields = {
        "trials": config.trials,
        "keep": config.keep,
        "candidates": config.candidates,
        "seed": config.seed,
        "max_samples_per_trial": config.max_samples_per_trial,
        "trial": asdict(config.trial),
        "region": asdict(config.region),
        "validation": asdict(config.validation),
    }
    return repr(sorted(fields.items()))


def inputs_digest(spec: SceneSpec, config: GenerationConfig) -> str:
    """SHA-256 over everything the set of `spec` generated under `config` depends on (module
    docstring)."""
    digest = hashlib.sha256(spec.key.encode())
    digest.update(Path(spec.hand_urdf).read_bytes() if spec.hand_urdf else b"")
    digest.update(parameters_text(config).encode())
    digest.update(code_digest().encode())
    return digest.hexdigest()


INPUTS_DIGEST_KEY = "generator_inputs_sha256"
