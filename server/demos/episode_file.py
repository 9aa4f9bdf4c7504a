"""The on-disk episode format (docs/episode_format.md): a header, line-delimited JSON samples
flushed one by one, and camera frames as JPEG files indexed by their own line-delimited list.

A crash can leave the last line of either list incomplete: readers keep every complete line
and drop the rest, so an episode survives up to its last complete sample.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

from server.demos.errors import EpisodeFileError
from server.teleop.records import CycleSample

FORMAT_VERSION = 1
EPISODES_DIR = "episodes"
HEADER = "episode.json"
SAMPLES = "samples.jsonl"
FRAMES = "frames.jsonl"
FRAME_DIR = "frames"


def _floats(values: Any) -> list[float] | None:
    if values is None:
        return None
    return [float(v) if math.isfinite(v) else None for v in values]


def _ints(values: Any) -> list[int] | None:
    return None if values is None else [int(v) for v in values]


def _confidence(wrist: Any) -> float | None:
    value = getattr(wrist, "confidence", None)  # a scripted source may have none
    return None if value is None else float(value)


def glove_vector(frame: Any) -> list[float] | None:
    """A GloveFrame as 21 angles (rad): theta_h row-major (15), abduction (5), thumb roll."""
    if frame is None:
        return None
    return _floats([*frame.theta_h.ravel(), *frame.abduction, frame.thumb_rotation])


def cycle_record(sample: CycleSample) -> dict[str, Any]:
    """The JSON object of one control cycle (see docs/episode_format.md for the keys)."""
    wrist = sample.wrist
    return {
        "kind": "cycle",
        "t": sample.at,
        "trigger": sample.trigger,
        "glove": glove_vector(sample.glove),
        "glove_stamp": sample.glove_stamp,
        "wrist": None if wrist is None else _floats(wrist.camera_T_wrist.ravel()),
        "wrist_confidence": _confidence(wrist),
        "camera_stamp": sample.camera_stamp,
        "arm_command": _floats(sample.arm_command),
        "arm_measured": _floats(sample.arm_measured),
        "hand_command": _ints(sample.hand_command),
        "hand_measured": _ints(sample.hand_measured),
        "hold": sample.hold,
        "latency": dict(sample.timings),
    }


def measured_record(at: float, arm: Any, hand: Any) -> dict[str, Any]:
    """The JSON object of one robot-state reading (the console's 20 Hz robot view)."""
    return {
        "kind": "measured",
        "t": at,
        "arm": _floats(arm),
        "hand": _ints(hand),
    }


def encode_line(record: dict[str, Any]) -> bytes:
    return json.dumps(record, separators=(",", ":"), allow_nan=False).encode() + b"\n"


def write_header(directory: Path, header: dict[str, Any]) -> None:
    """Write the header atomically (a crash leaves either none or a whole one)."""
    directory.mkdir(parents=True, exist_ok=True)
    tmp = directory / (HEADER + ".tmp")
    tmp.write_text(json.dumps({"format_version": FORMAT_VERSION, **header}, indent=1))
    os.replace(tmp, directory / HEADER)


def read_header(directory: Path) -> dict[str, Any]:
    try:
        return json.loads((directory / HEADER).read_text())
    except (OSError, ValueError) as e:
        raise EpisodeFileError(f"episode header {directory / HEADER} unreadable: {e}") from e


@dataclass(frozen=True)
class LineLog:
    """The complete records of a line-delimited file and how many trailing bytes were dropped
    (an incomplete last record)."""

    records: tuple[dict[str, Any], ...]
    dropped_bytes: int


def read_lines(path: Path) -> LineLog:
    """Every complete JSON line of `path` (missing file: none), up to the first broken one."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return LineLog((), 0)
    except OSError as e:
        raise EpisodeFileError(f"cannot read {path}: {e}") from e
    records: list[dict[str, Any]] = []
    good = 0
    for line in _complete_lines(data):
        try:
            record = json.loads(line)
        except ValueError:
            break
        if not isinstance(record, dict):
            break
        records.append(record)
        good += len(line) + 1
    return LineLog(tuple(records), len(data) - good)


def _complete_lines(data: bytes) -> Iterator[bytes]:
    start = 0
    while (end := data.find(b"\n", start)) != -1:
        yield data[start:end]
        start = end + 1


def frame_name(index: int) -> str:
    return f"{FRAME_DIR}/{index:06d}.jpg"


def write_frame(directory: Path, index: int, jpeg: bytes, index_file: BinaryIO,
                at: float, camera_index: int) -> None:  # fmt: skip
    """Write one JPEG, then its line in the frame list (so a listed frame is always whole)."""
    name = frame_name(index)
    (directory / name).write_bytes(jpeg)
    index_file.write(encode_line({"i": index, "t": at, "camera_frame": camera_index, "f": name}))
    index_file.flush()
