"""Runs the guided finger calibration (mapping/finger_calibration.py) on real devices.

For each step the hand is commanded to the step's pulses; once the operator has mimicked the
robot finger, `record()` averages `samples_per_step` new glove frames into the step. The CLI
(`atconsole calibrate fingers`) and the console drive the same session.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from pathlib import Path

from drivers.glove.glove import GloveDriver
from drivers.hand.hand import HandDriver, PulseCommand
from mapping import finger_calibration as calib
from mapping import lut_file
from mapping.finger_lut import FingerLookup

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class SessionResult:
    lookup: FingerLookup
    report: calib.CalibrationReport


class FingerCalibrationSession:
    """One calibration pass; thread-safe, one step at a time."""

    def __init__(
        self,
        hand: HandDriver,
        glove: GloveDriver,
        plan: calib.CalibrationPlan,
        base: FingerLookup,
        frame_timeout: float = 1.0,
    ) -> None:
        self.hand, self.glove, self.base = hand, glove, base
        self.frame_timeout = frame_timeout
        self._state = calib.start(plan)
        self._lock = threading.Lock()

    @property
    def done(self) -> bool:
        return self._state.done

    @property
    def progress(self) -> tuple[int, int]:
        """(steps done or skipped, steps planned)."""
        return self._state.index, len(self._state.plan.steps)

    def prompt(self) -> str:
        """What the operator should do now."""
        step = self._state.current_step
        if step is None:
            return "calibration finished"
        done, total = self.progress
        return f"step {done + 1}/{total}: mimic the robot's {step.actuator} at {step.pulse} pulses"

    def present(self) -> None:
        """Command the hand to the current step's pulses (the posture to mimic)."""
        pulses = calib.target_pulses(self._state)
        if pulses is not None:
            self.hand.send_pulses(PulseCommand.from_sequence(pulses))

    def record(self) -> calib.CalibrationState:
        """Average the next `samples_per_step` glove frames into the current step, then present
        the next step. DriverError if the glove goes silent (nothing is recorded then)."""
        with self._lock:
            state = self._state
            if state.done:
                raise calib.FingerCalibrationError("calibration is finished; nothing to record")
            index = None
            target = state.index + 1
            while state.index < target:
                frame = self.glove.wait_for_frame(self.frame_timeout, index)
                index = frame.frame_index
                state = calib.add_sample(state, frame)
            self._state = state
            self.present()
            return state

    def skip(self) -> None:
        with self._lock:
            self._state = calib.skip_step(self._state)
            self.present()

    def result(self) -> SessionResult:
        """The calibrated lookup (uncalibrated actuators keep the base tables) and its report."""
        tables, report = calib.finish(self._state)
        return SessionResult(calib.build_lookup(tables, self.base), report)

    def save(self, path: str | Path, description: str = "") -> SessionResult:
        result = self.result()
        text = description or "finger calibration: " + (
            "ok" if result.report.ok else "; ".join(result.report.issues())
        )
        lut_file.dump(result.lookup, path, text)
        logger.info("lookup tables written to %s", path)
        return result
