"""An episode read back from its files as arrays, and resampled at a fixed rate (replay, export).

Resampling holds the last value (zero-order hold): at each tick the newest command, measurement
and camera frame taken at or before it. Before the first command of a channel the command is
the measured position (nothing moved it yet); a channel never measured holds its first command.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from server.demos import episode_file
from server.demos.errors import EpisodeFileError

ARM_JOINTS = 7
HAND_ACTUATORS = 7
TICK_TOLERANCE_S = 1e-6
"""A sample taken this little after a tick counts as taken at it (float rounding of stamps)."""


@dataclass(frozen=True, eq=False)
class EpisodeData:
    """The complete records of one episode; times are seconds from its first cycle sample.

    `t` (N,) float64; `arm_command`, `arm_measured` (N, 7) rad and `hand_command`,
    `hand_measured` (N, 7) pulses, NaN where the cycle had none; `hold` (N,) reason or None;
    `measured_t` (M,) with `measured_arm`, `measured_hand` (M, 7) from the robot-view stream;
    `frame_t` (F,) with `frame_files` (F,) paths of the JPEGs; `dropped_bytes`: an incomplete
    last record left out.
    """

    directory: Path
    header: dict[str, Any]
    t: NDArray[np.float64]
    arm_command: NDArray[np.float64]
    arm_measured: NDArray[np.float64]
    hand_command: NDArray[np.float64]
    hand_measured: NDArray[np.float64]
    hold: tuple[str | None, ...]
    measured_t: NDArray[np.float64]
    measured_arm: NDArray[np.float64]
    measured_hand: NDArray[np.float64]
    frame_t: NDArray[np.float64]
    frame_files: tuple[Path, ...]
    dropped_bytes: int

    @property
    def samples(self) -> int:
        return len(self.t)

    @property
    def duration_s(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0


def _matrix(rows: list[Any], width: int) -> NDArray[np.float64]:
    out = np.full((len(rows), width), np.nan)
    for i, row in enumerate(rows):
        if row is not None and len(row) == width:
            out[i] = [np.nan if v is None else v for v in row]
    return out


def load(directory: Path) -> EpisodeData:
    """Read an episode directory (EpisodeFileError if its header is missing)."""
    directory = Path(directory)
    header = episode_file.read_header(directory)
    log = episode_file.read_lines(directory / episode_file.SAMPLES)
    cycles = [r for r in log.records if r.get("kind") == "cycle"]
    measured = [r for r in log.records if r.get("kind") == "measured"]
    frames = episode_file.read_lines(directory / episode_file.FRAMES).records
    frames = tuple(f for f in frames if (directory / str(f.get("f", ""))).is_file())
    times = [float(r["t"]) for r in cycles]
    origin = times[0] if times else 0.0
    return EpisodeData(
        directory=directory,
        header=header,
        t=np.asarray(times, dtype=np.float64) - origin,
        arm_command=_matrix([r.get("arm_command") for r in cycles], ARM_JOINTS),
        arm_measured=_matrix([r.get("arm_measured") for r in cycles], ARM_JOINTS),
        hand_command=_matrix([r.get("hand_command") for r in cycles], HAND_ACTUATORS),
        hand_measured=_matrix([r.get("hand_measured") for r in cycles], HAND_ACTUATORS),
        hold=tuple(r.get("hold") for r in cycles),
        measured_t=np.asarray([float(r["t"]) for r in measured], dtype=np.float64) - origin,
        measured_arm=_matrix([r.get("arm") for r in measured], ARM_JOINTS),
        measured_hand=_matrix([r.get("hand") for r in measured], HAND_ACTUATORS),
        frame_t=np.asarray([float(f["t"]) for f in frames], dtype=np.float64) - origin,
        frame_files=tuple(directory / str(f["f"]) for f in frames),
        dropped_bytes=log.dropped_bytes,
    )


def _hold_last(
    times: NDArray[np.float64], values: NDArray[np.float64], ticks: NDArray[np.float64]
) -> NDArray[np.float64]:
    """At each tick the newest finite row of `values` taken at or before it (NaN if none)."""
    finite = np.all(np.isfinite(values), axis=1) if len(values) else np.zeros(0, bool)
    times, values = times[finite], values[finite]
    out = np.full((len(ticks), values.shape[1] if values.ndim == 2 else 0), np.nan)
    if len(times) == 0:
        return out
    index = np.searchsorted(times, ticks + TICK_TOLERANCE_S, side="right") - 1
    ok = index >= 0
    out[ok] = values[index[ok]]
    return out


def _fill(primary: NDArray[np.float64], *fallbacks: NDArray[np.float64]) -> NDArray[np.float64]:
    """`primary` with its NaN rows taken from the first fallback that has them; rows still
    unknown take the first known row after them (or 0 if none is known)."""
    out = primary.copy()
    for fallback in fallbacks:
        missing = ~np.all(np.isfinite(out), axis=1)
        out[missing] = fallback[missing]
    known = np.flatnonzero(np.all(np.isfinite(out), axis=1))
    if len(known) == 0:
        return np.zeros_like(out)
    first = known[0]
    out[:first] = out[first]
    missing = ~np.all(np.isfinite(out), axis=1)
    # Later gaps cannot occur (held values never become unknown again), but stay safe.
    out[missing] = 0.0
    return out


@dataclass(frozen=True, eq=False)
class Timeline:
    """An episode at `fps`: tick k at k / fps s; `state` (K, 14) = measured arm (7, rad) +
    measured hand (7, pulses); `action` (K, 14) = commanded arm + hand; `frame` (K,) index
    into the episode's frame files (-1: no frame yet); `hold` (K,) reason or None."""

    fps: int
    t: NDArray[np.float64]
    state: NDArray[np.float64]
    action: NDArray[np.float64]
    frame: NDArray[np.int64]
    hold: tuple[str | None, ...]


def resample(data: EpisodeData, fps: int) -> Timeline:
    """The episode at `fps` ticks per second, from its first to its last cycle sample."""
    if fps <= 0:
        raise EpisodeFileError(f"fps must be > 0, got {fps}")
    count = int(np.floor(data.duration_s * fps + 1e-9)) + 1 if data.samples else 0
    ticks = np.arange(count, dtype=np.float64) / fps
    arm_meas = _hold_last(data.t, data.arm_measured, ticks)
    arm_meas_view = _hold_last(data.measured_t, data.measured_arm, ticks)
    hand_meas = _hold_last(data.t, data.hand_measured, ticks)
    hand_meas_view = _hold_last(data.measured_t, data.measured_hand, ticks)
    # The robot view's reading and the cycle's: whichever is newer is the better one; the
    # cycle's arm reading comes every cycle, so it wins when there is one.
    arm_cmd = _hold_last(data.t, data.arm_command, ticks)
    hand_cmd = _hold_last(data.t, data.hand_command, ticks)
    arm_state = _fill(arm_meas, arm_meas_view, arm_cmd)
    hand_state = _fill(hand_meas_view, hand_meas, hand_cmd)
    action = np.hstack([_fill(arm_cmd, arm_state), _fill(hand_cmd, hand_state)])
    after = ticks + TICK_TOLERANCE_S
    frame = np.searchsorted(data.frame_t, after, side="right") - 1
    index = np.clip(np.searchsorted(data.t, after, side="right") - 1, 0, None)
    hold = tuple(data.hold[i] for i in index) if data.samples else ()
    return Timeline(
        fps=fps,
        t=ticks,
        state=np.hstack([arm_state, hand_state]),
        action=action,
        frame=frame.astype(np.int64),
        hold=hold,
    )
