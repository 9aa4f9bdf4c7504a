"""`atconsole generate --catalogue DIR`: one AT file per appliance YAML of a folder.

Each part's set is written (atomically) as soon as it is generated, under `<out>/<name>.parts/`,
and the appliance's AT file `<out>/<name>.json` once all its parts are; a run that was
interrupted resumes from the parts already done (those generated with the same seed, sizes and
mesh). A part whose generation fails PART_ATTEMPTS times is reported and the others go on."""

from __future__ import annotations

import logging
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from sim import appliance as appliance_data
from sim import at_file
from sim.affordance_template import ATSet
from sim.errors import ATFileError, SimError
from sim.generation import GenerationConfig, generate
from sim.scene_spec import SceneSpec, appliance_scene_specs

logger = logging.getLogger(__name__)

PART_ATTEMPTS = 2


@dataclass(frozen=True)
class PartOutcome:
    """One row of the summary: `status` generated, resumed or failed."""

    appliance: str
    component: str
    status: str
    ats: int = 0
    trials: int = 0
    caging: int = 0
    seconds: float = 0.0
    error: str = ""


def catalogue_files(folder: Path) -> list[Path]:
    """The appliance YAMLs of `folder`, in name order."""
    if not folder.is_dir():
        raise FileNotFoundError(f"catalogue folder {folder} does not exist")
    files = sorted(p for p in folder.iterdir() if p.suffix in (".yaml", ".yml"))
    if not files:
        raise FileNotFoundError(f"catalogue folder {folder} holds no appliance YAML")
    return files


def run_catalogue(
    folder: Path, out_dir: Path, config: GenerationConfig, show_progress: bool = True
) -> list[PartOutcome]:
    """Generate every part of every appliance of `folder` into `out_dir`; one outcome per part
    (or per appliance file that could not be read)."""
    outcomes: list[PartOutcome] = []
    plans: list[tuple[str, list[SceneSpec]]] = []
    for path in catalogue_files(folder):
        try:
            plans.append((path.stem, appliance_scene_specs(appliance_data.load(path))))
        except SimError as e:
            outcomes.append(PartOutcome(path.stem, "-", "failed", error=str(e)))
    out_dir.mkdir(parents=True, exist_ok=True)
    total = sum(len(specs) for _, specs in plans)
    with tqdm(
        total=total, unit="part", desc="catalogue", disable=not show_progress, file=sys.stderr
    ) as bar:
        for name, specs in plans:
            outcomes += _appliance(name, specs, out_dir, config, bar)
    return outcomes


def _appliance(
    name: str, specs: list[SceneSpec], out_dir: Path, config: GenerationConfig, bar: tqdm
) -> list[PartOutcome]:
    final = out_dir / f"{name}.json"
    parts_dir = out_dir / f"{name}.parts"
    finished = {s.component: s for s in _load(final)}
    sets: list[ATSet] = []
    outcomes: list[PartOutcome] = []
    for spec in specs:
        part_file = parts_dir / f"{spec.component}.json"
        done = [s for s in [finished.get(spec.component), *_load(part_file)] if s is not None]
        at_set = next((s for s in done if _same_run(s, spec, config)), None)
        if at_set is not None:
            outcomes.append(_row(name, at_set, "resumed", 0.0))
        else:
            started = time.perf_counter()
            at_set, error = _generate_part(name, spec, config, bar)
            seconds = time.perf_counter() - started
            if at_set is None:
                outcomes.append(PartOutcome(name, spec.component, "failed", seconds=seconds,
                                            error=error))  # fmt: skip
            else:
                parts_dir.mkdir(exist_ok=True)
                at_file.dump([at_set], part_file)
                outcomes.append(_row(name, at_set, "generated", seconds))
        if at_set is not None:
            sets.append(at_set)
        bar.update(1)
    if len(sets) == len(specs):
        if any(finished.get(s.component) is not s for s in sets):  # not all from the file
            at_file.dump(sets, final)
        shutil.rmtree(parts_dir, ignore_errors=True)
    return outcomes


def _generate_part(
    name: str, spec: SceneSpec, config: GenerationConfig, bar: tqdm
) -> tuple[ATSet | None, str]:
    """The part's set, or None and the last error after PART_ATTEMPTS failed attempts."""

    def progress(done: int, total: int, caging: int) -> None:
        bar.set_postfix(part=f"{name}/{spec.component}", trials=f"{done}/{total}", caging=caging)

    error = ""
    for attempt in range(1, PART_ATTEMPTS + 1):
        try:
            return generate(spec, config, progress), ""
        except Exception as e:  # any failure of one part: reported, and the others go on
            error = f"{type(e).__name__}: {e}"
            logger.warning("%s/%s, attempt %d: %s", name, spec.component, attempt, error)
    return None, error


def _load(path: Path) -> list[ATSet]:
    if not path.exists():
        return []
    try:
        return at_file.load(path)
    except ATFileError as e:
        logger.warning("%s is not a complete AT file, generating again: %s", path, e)
        return []


def _same_run(at_set: ATSet, spec: SceneSpec, config: GenerationConfig) -> bool:
    """`at_set` is what this run would generate for `spec` (same mesh, seed and sizes)."""
    p = at_set.parameters
    return (
        at_set.component == spec.component
        and at_set.mesh_sha256 == spec.mesh_sha256
        and at_set.seed == config.seed
        and (p.get("trials"), p.get("keep"), p.get("candidates"))
        == (config.trials, config.keep, config.candidates)
    )


def _row(name: str, at_set: ATSet, status: str, seconds: float) -> PartOutcome:
    stats = at_set.stats
    return PartOutcome(
        name,
        at_set.component,
        status,
        ats=len(at_set.templates),
        trials=stats.trials_run,
        caging=stats.caging_trials,
        seconds=seconds,
    )


def summary_table(outcomes: list[PartOutcome]) -> str:
    """The outcomes as a plain-text table, then the failures' errors."""
    width = max([len("appliance"), *(len(o.appliance) for o in outcomes)])
    lines = [f"{'appliance':<{width}} {'part':<6} {'status':<9} {'ATs':>4} {'trials':>6} "
             f"{'caging':>6} {'s':>7}"]  # fmt: skip
    for o in outcomes:
        lines.append(
            f"{o.appliance:<{width}} {o.component:<6} {o.status:<9} {o.ats:>4} {o.trials:>6} "
            f"{o.caging:>6} {o.seconds:>7.1f}"
        )
    counts = {s: sum(o.status == s for o in outcomes) for s in ("generated", "resumed", "failed")}
    lines.append(", ".join(f"{n} {s}" for s, n in counts.items()))
    lines += [f"failed: {o.appliance}/{o.component}: {o.error}" for o in outcomes if o.error]
    return "\n".join(lines) + "\n"
