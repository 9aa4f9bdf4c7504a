"""Guided calibration of the lookup tables as a pure state machine (no I/O, no clock).

Procedure: for each step of a plan the robot holds `target_pulses(state)` (the calibrated
actuator at the step's pulse, the others at the plan's rest pulses), the operator mimics the
robot finger, and the caller feeds glove samples with `add_sample` (or `add_posture`); after
`samples_per_step` samples their mean is recorded and the next step begins. `skip_step` leaves a
step out (reported as missing). `finish` averages all recordings per (actuator, pulse) into
PostureTables and returns a CalibrationReport:

* coverage: the pulse span recorded per actuator as a fraction of its range, missing pulses;
* consistency: a pulse recorded twice (the default plan sweeps up then down) whose two mean
  postures are farther apart than `repeat_tolerance` rad is flagged;
* monotonic curl: flexion curl (sum of the 3 angles, rad) must not drop by more than
  `monotonic_tolerance` from one pulse to the next; a thumb yaw/roll angle must not move
  against the overall direction (first -> last pulse) by more than that.

Postures are the table inputs of mapping/finger_lut.py: theta_h row (3,) rad for a flexion,
thumb abduction or rotation (1,) rad for thumb yaw / roll.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from mapping.finger_lut import (
    ACTUATOR_BY_NAME,
    FLEX_ACTUATORS,
    FingerLookup,
    LutError,
    PostureSource,
    PostureTable,
    actuator_posture,
    posture_dim,
)
from sim.hand_spec import ACTUATOR_NAMES

logger = logging.getLogger(__name__)


class FingerCalibrationError(LutError):
    """A calibration plan or sample is malformed, or the session is used out of order."""


@dataclass(frozen=True)
class CalibrationStep:
    """Hold `actuator` at `pulse` while the operator mimics the robot finger."""

    actuator: str
    pulse: int


@dataclass(frozen=True)
class CalibrationPlan:
    """Steps in order; samples averaged per step; rest pulses (eq. 3 order); tolerances in rad."""

    steps: tuple[CalibrationStep, ...]
    samples_per_step: int = 10
    rest_pulses: tuple[int, ...] = (0,) * 7
    repeat_tolerance: float = 0.15
    monotonic_tolerance: float = 0.05

    def __post_init__(self) -> None:
        if not self.steps:
            raise FingerCalibrationError("a calibration plan needs at least one step")
        for i, s in enumerate(self.steps):
            spec = ACTUATOR_BY_NAME.get(s.actuator)
            if spec is None:
                raise FingerCalibrationError(f"steps[{i}]: unknown actuator {s.actuator!r}")
            if not isinstance(s.pulse, int) or not spec.pulse_min <= s.pulse <= spec.pulse_max:
                raise FingerCalibrationError(
                    f"steps[{i}]: pulse {s.pulse!r} outside {s.actuator}'s range "
                    f"{spec.pulse_min}..{spec.pulse_max}"
                )
        if not isinstance(self.samples_per_step, int) or self.samples_per_step < 1:
            raise FingerCalibrationError(
                f"samples_per_step must be >= 1, got {self.samples_per_step!r}"
            )
        if len(self.rest_pulses) != 7:
            raise FingerCalibrationError(f"rest_pulses needs 7 values, got {len(self.rest_pulses)}")
        for name in ("repeat_tolerance", "monotonic_tolerance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise FingerCalibrationError(
                    f"{name} must be a finite angle >= 0 rad, got {value!r}"
                )


def sweep_plan(
    actuators: Sequence[str] = ACTUATOR_NAMES,
    flex_step: int = 250,
    thumb_step: int = 125,
    return_sweep: bool = True,
    samples_per_step: int = 10,
) -> CalibrationPlan:
    """Each actuator from its minimum to its maximum pulse (and back down if `return_sweep`)."""
    steps: list[CalibrationStep] = []
    for name in actuators:
        spec = ACTUATOR_BY_NAME.get(name)
        if spec is None:
            raise FingerCalibrationError(f"unknown actuator {name!r}; accepted: {ACTUATOR_NAMES}")
        increment = flex_step if name in FLEX_ACTUATORS else thumb_step
        up = list(range(spec.pulse_min, spec.pulse_max + 1, increment))
        if up[-1] != spec.pulse_max:
            up.append(spec.pulse_max)
        pulses = up + (up[-2::-1] if return_sweep else [])
        steps += [CalibrationStep(name, p) for p in pulses]
    return CalibrationPlan(tuple(steps), samples_per_step=samples_per_step)


@dataclass(frozen=True)
class Recording:
    """Mean posture (rad) of one completed step and its spread (max sample distance, rad)."""

    actuator: str
    pulse: int
    posture: tuple[float, ...]
    samples: int
    spread: float


@dataclass(frozen=True)
class CalibrationState:
    """Where a session is: the step index, samples of the current step, results so far."""

    plan: CalibrationPlan
    index: int = 0
    samples: tuple[tuple[float, ...], ...] = ()
    recordings: tuple[Recording, ...] = ()
    skipped: tuple[CalibrationStep, ...] = ()

    @property
    def done(self) -> bool:
        """True once every step was recorded or skipped."""
        return self.index >= len(self.plan.steps)

    @property
    def current_step(self) -> CalibrationStep | None:
        """The step being recorded, None when done."""
        return None if self.done else self.plan.steps[self.index]


def start(plan: CalibrationPlan) -> CalibrationState:
    """A new session at the plan's first step."""
    return CalibrationState(plan)


def target_pulses(state: CalibrationState) -> tuple[int, ...] | None:
    """The 7 pulses (eq. 3 order) the robot should hold for the current step, None when done."""
    step = state.current_step
    if step is None:
        return None
    pulses = list(state.plan.rest_pulses)
    pulses[ACTUATOR_NAMES.index(step.actuator)] = step.pulse
    return tuple(pulses)


def add_posture(state: CalibrationState, posture: ArrayLike) -> CalibrationState:
    """Add one sample (rad) for the current step; records and advances after enough samples."""
    step = state.current_step
    if step is None:
        raise FingerCalibrationError("calibration is finished; no step takes samples")
    dim = posture_dim(step.actuator)
    x = np.asarray(posture, dtype=np.float64).reshape(-1)
    if x.shape != (dim,):
        raise FingerCalibrationError(
            f"{step.actuator} sample needs {dim} angles (rad), got {x.size}"
        )
    if not np.all(np.isfinite(x)):
        raise FingerCalibrationError(
            f"{step.actuator} sample {x.tolist()} is not finite (rejected)"
        )
    samples = state.samples + (tuple(float(v) for v in x),)
    if len(samples) < state.plan.samples_per_step:
        return replace(state, samples=samples)
    arr = np.array(samples)
    mean = arr.mean(axis=0)
    spread = float(np.linalg.norm(arr - mean, axis=1).max())
    rec = Recording(step.actuator, step.pulse, tuple(float(v) for v in mean), len(samples), spread)
    logger.debug("calibration %s @ %d: %s (spread %.3f rad)", rec.actuator, rec.pulse, mean, spread)
    return replace(state, index=state.index + 1, samples=(), recordings=state.recordings + (rec,))


def add_sample(state: CalibrationState, source: PostureSource) -> CalibrationState:
    """add_posture with the current step's table input read from a GloveFrame-like `source`."""
    step = state.current_step
    if step is None:
        raise FingerCalibrationError("calibration is finished; no step takes samples")
    return add_posture(state, actuator_posture(source, step.actuator))


def skip_step(state: CalibrationState) -> CalibrationState:
    """Leave the current step out (its samples are dropped); reported as missing."""
    step = state.current_step
    if step is None:
        raise FingerCalibrationError("calibration is finished; nothing to skip")
    return replace(state, index=state.index + 1, samples=(), skipped=state.skipped + (step,))


@dataclass(frozen=True)
class ActuatorReport:
    """Coverage and consistency of one actuator's recordings (pulses, angles in rad)."""

    actuator: str
    pulses: tuple[int, ...]  # distinct recorded pulses, ascending
    coverage: float  # recorded pulse span / actuator range, 0..1
    missing: tuple[int, ...]  # planned pulses never recorded
    inconsistent: tuple[tuple[int, float], ...]  # (pulse, distance between its recordings)
    non_monotonic: tuple[tuple[int, int, float], ...]  # (pulse_a, pulse_b, reversal in rad)

    @property
    def ok(self) -> bool:
        """Full coverage, nothing missing, consistent and monotonic."""
        full = self.coverage >= 1.0 and not self.missing
        return full and not self.inconsistent and not self.non_monotonic


@dataclass(frozen=True)
class CalibrationReport:
    """Per-actuator reports (plan order) and whether every planned step was done."""

    actuators: tuple[ActuatorReport, ...]
    complete: bool

    @property
    def ok(self) -> bool:
        """True iff the session is complete and every actuator report is ok."""
        return self.complete and all(a.ok for a in self.actuators)

    def issues(self) -> tuple[str, ...]:
        """Readable findings, one per problem."""
        out = [] if self.complete else ["calibration not finished"]
        for a in self.actuators:
            if a.coverage < 1.0:
                out.append(f"{a.actuator}: covers {a.coverage:.0%} of its pulse range")
            if a.missing:
                out.append(f"{a.actuator}: pulses {list(a.missing)} not recorded")
            out += [
                f"{a.actuator}: pulse {p} recorded twice {d:.3f} rad apart"
                for p, d in a.inconsistent
            ]
            out += [
                f"{a.actuator}: posture reverses by {r:.3f} rad between pulses {p} and {q}"
                for p, q, r in a.non_monotonic
            ]
        return tuple(out)


def _actuator_report(
    plan: CalibrationPlan, actuator: str, recs: list[Recording], planned: set[int]
) -> tuple[ActuatorReport, dict[int, np.ndarray]]:
    spec = ACTUATOR_BY_NAME[actuator]
    by_pulse: dict[int, list[Recording]] = {}
    for r in recs:
        by_pulse.setdefault(r.pulse, []).append(r)
    inconsistent = []
    means: dict[int, np.ndarray] = {}
    for pulse in sorted(by_pulse):
        group = by_pulse[pulse]
        postures = np.array([r.posture for r in group])
        weights = np.array([r.samples for r in group], dtype=np.float64)
        means[pulse] = (postures * weights[:, None]).sum(axis=0) / weights.sum()
        if len(group) > 1:
            diff = postures[:, None, :] - postures[None, :, :]
            distance = float(np.linalg.norm(diff, axis=2).max())
            if distance > plan.repeat_tolerance:
                inconsistent.append((pulse, distance))
    pulses = tuple(sorted(means))
    span = (pulses[-1] - pulses[0]) / (spec.pulse_max - spec.pulse_min) if pulses else 0.0
    non_monotonic = []
    if len(pulses) >= 2:
        values = [float(means[p].sum()) for p in pulses]  # flexion curl, or the 1-D thumb angle
        direction = (
            1.0 if actuator in FLEX_ACTUATORS else math.copysign(1.0, values[-1] - values[0])
        )
        for a, b, va, vb in zip(pulses, pulses[1:], values, values[1:], strict=False):
            reversal = -(vb - va) * direction
            if reversal > plan.monotonic_tolerance:
                non_monotonic.append((a, b, reversal))
    report = ActuatorReport(
        actuator,
        pulses,
        float(span),
        tuple(sorted(planned - set(pulses))),
        tuple(inconsistent),
        tuple(non_monotonic),
    )
    return report, means


def finish(state: CalibrationState) -> tuple[dict[str, PostureTable], CalibrationReport]:
    """Tables (actuator -> PostureTable, for actuators with >= 2 recorded pulses) and report."""
    order = list(dict.fromkeys(s.actuator for s in state.plan.steps))
    reports, tables = [], {}
    for actuator in order:
        planned = {s.pulse for s in state.plan.steps if s.actuator == actuator}
        recs = [r for r in state.recordings if r.actuator == actuator]
        actuator_report, means = _actuator_report(state.plan, actuator, recs, planned)
        reports.append(actuator_report)
        if len(means) >= 2:
            pulses = sorted(means)
            tables[actuator] = PostureTable.from_entries(
                actuator, pulses, [means[p] for p in pulses]
            )
    report = CalibrationReport(tuple(reports), complete=state.done)
    for issue in report.issues():
        logger.warning("calibration: %s", issue)
    return tables, report


def build_lookup(tables: Mapping[str, PostureTable], fallback: FingerLookup) -> FingerLookup:
    """`fallback` with every table found in `tables` replaced by the calibrated one."""
    for name, table in tables.items():
        if table.actuator != name:
            raise FingerCalibrationError(f"table under {name!r} is for {table.actuator!r}")
    return FingerLookup(
        tuple(tables.get(t.actuator, t) for t in fallback.tables), hand_model=fallback.hand_model
    )
