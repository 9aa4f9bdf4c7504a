"""BVH motion files: read HIERARCHY + MOTION (frame time, channel values) and write them back."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drivers.errors import DriverError

_ROTATIONS = ("Xrotation", "Yrotation", "Zrotation")
_POSITIONS = ("Xposition", "Yposition", "Zposition")


def default_demo_bvh_path() -> Path:
    """The packaged demo recording `assets/glove/demo_right_hand.bvh` (see make_demo_bvh)."""
    return Path(__file__).resolve().parents[2] / "assets" / "glove" / "demo_right_hand.bvh"


class BvhFileError(DriverError, ValueError):
    """A BVH file is malformed (structure, channel names, frame count or values)."""


@dataclass(frozen=True)
class BvhJoint:
    """One joint: parent index (-1 for the root), offset from the parent (file units, cm for
    Axis), channel names in file order and the End Site offset if it is a leaf."""

    name: str
    parent: int
    offset: tuple[float, float, float]
    channels: tuple[str, ...]
    end_site: tuple[float, float, float] | None = None


@dataclass(frozen=True, eq=False)
class BvhFile:
    """A parsed BVH file. `motion` is a read-only (frames, channels) float64 array."""

    joints: tuple[BvhJoint, ...]
    frame_time: float
    motion: np.ndarray

    @property
    def frame_rate(self) -> float:
        """Frames per second."""
        return 1.0 / self.frame_time

    @property
    def n_frames(self) -> int:
        """Number of MOTION frames."""
        return int(self.motion.shape[0])

    def joint_names(self) -> tuple[str, ...]:
        """Joint names in file order."""
        return tuple(j.name for j in self.joints)

    def channel_starts(self) -> np.ndarray:
        """(joints,) index of each joint's first channel in a motion row."""
        counts = np.array([len(j.channels) for j in self.joints], dtype=np.intp)
        return np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.intp)

    def rotation_order(self, joint: int) -> str:
        """Rotation order of joint `joint` as its rotation channels are listed, e.g. 'YXZ'."""
        return "".join(c[0] for c in self.joints[joint].channels if c in _ROTATIONS)

    def rotation_columns(self, joint: int) -> np.ndarray:
        """(3,) motion columns of joint `joint`'s rotation channels, in file order."""
        start = int(self.channel_starts()[joint])
        chans = self.joints[joint].channels
        return np.array([start + i for i, c in enumerate(chans) if c in _ROTATIONS], dtype=np.intp)


def read(path: str | Path) -> BvhFile:
    """Parse a BVH file; BvhFileError with the line number when it is malformed."""
    file = Path(path)
    try:
        text = file.read_text(encoding="utf-8")
    except OSError as e:
        raise BvhFileError(f"cannot read BVH file {file}: {e}") from e
    return parse(text, source=str(file))


def parse(text: str, source: str = "<bvh>") -> BvhFile:
    """Parse BVH text (see `read`)."""
    lines = text.splitlines()
    try:
        motion_at = next(i for i, line in enumerate(lines) if line.strip() == "MOTION")
    except StopIteration:
        raise BvhFileError(f"{source}: no MOTION section") from None
    joints = _parse_hierarchy(lines[:motion_at], source)
    frames, frame_time, start = _parse_motion_header(lines, motion_at, source)
    n_channels = sum(len(j.channels) for j in joints)
    rows = [line for line in lines[start:] if line.strip()]
    if len(rows) != frames:
        raise BvhFileError(f"{source}: 'Frames: {frames}' but {len(rows)} motion lines")
    try:
        motion = np.array([[float(v) for v in row.split()] for row in rows], dtype=np.float64)
    except ValueError as e:
        raise BvhFileError(f"{source}: bad motion value: {e}") from e
    if frames and motion.shape != (frames, n_channels):
        raise BvhFileError(
            f"{source}: motion lines must have {n_channels} values (the channel count)"
        )
    if not np.isfinite(motion).all():
        raise BvhFileError(f"{source}: motion holds NaN or infinite values")
    motion = motion.reshape(frames, n_channels)
    motion.setflags(write=False)
    return BvhFile(joints=tuple(joints), frame_time=frame_time, motion=motion)


def _parse_hierarchy(lines: Sequence[str], source: str) -> list[BvhJoint]:
    joints: list[dict[str, Any]] = []  # BvhJoint fields, filled in as the lines arrive
    stack: list[int] = []
    pending: dict[str, Any] | None = None
    in_end_site = False
    for number, raw in enumerate(lines, start=1):
        words = raw.split()
        if not words or words[0] == "HIERARCHY":
            continue
        key = words[0]
        where = f"{source}:{number}"
        if key in ("ROOT", "JOINT"):
            if len(words) != 2 or (key == "ROOT") != (not joints):
                raise BvhFileError(f"{where}: expected one ROOT first, then JOINT <name>")
            pending = {"name": words[1], "parent": stack[-1] if stack else -1}
        elif key == "End" and words[1:] == ["Site"]:
            in_end_site = True
        elif key == "{":
            if pending is not None:
                joints.append({**pending, "offset": None, "channels": (), "end_site": None})
                stack.append(len(joints) - 1)
                pending = None
            elif not in_end_site:
                raise BvhFileError(f"{where}: '{{' without a joint")
        elif key == "}":
            if in_end_site:
                in_end_site = False
            elif stack:
                stack.pop()
            else:
                raise BvhFileError(f"{where}: unbalanced '}}'")
        elif key == "OFFSET":
            offset = _floats(words[1:], 3, where)
            if in_end_site:
                joints[stack[-1]]["end_site"] = offset
            elif stack:
                joints[stack[-1]]["offset"] = offset
        elif key == "CHANNELS":
            count = int(words[1]) if len(words) > 1 and words[1].isdigit() else -1
            chans = tuple(words[2:])
            if count != len(chans) or any(c not in _ROTATIONS + _POSITIONS for c in chans):
                raise BvhFileError(f"{where}: bad CHANNELS line {raw.strip()!r}")
            joints[stack[-1]]["channels"] = chans
        else:
            raise BvhFileError(f"{where}: unexpected {key!r}")
    if stack or not joints:
        raise BvhFileError(f"{source}: HIERARCHY is empty or its braces are unbalanced")
    missing = [j["name"] for j in joints if j["offset"] is None]
    if missing:
        raise BvhFileError(f"{source}: joints without OFFSET: {missing}")
    return [BvhJoint(**j) for j in joints]


def _parse_motion_header(lines: Sequence[str], at: int, source: str) -> tuple[int, float, int]:
    header = " ".join(lines[at + 1 : at + 3])
    frames = re.search(r"Frames:\s*(\d+)", header)
    frame_time = re.search(r"Frame Time:\s*([0-9.eE+-]+)", header)
    if not frames or not frame_time:
        raise BvhFileError(f"{source}: MOTION needs 'Frames: N' and 'Frame Time: T'")
    dt = float(frame_time.group(1))
    if not 0 < dt < 10:
        raise BvhFileError(f"{source}: Frame Time must be in (0, 10) s, got {dt}")
    return int(frames.group(1)), dt, at + 3


def _floats(words: Sequence[str], n: int, where: str) -> tuple[float, ...]:
    try:
        values = tuple(float(w) for w in words)
    except ValueError as e:
        raise BvhFileError(f"{where}: {e}") from e
    if len(values) != n:
        raise BvhFileError(f"{where}: expected {n} numbers, got {len(values)}")
    return values


def format_bvh(bvh: BvhFile, decimals: int = 3) -> str:
    """BVH text of `bvh` (tab indented, values with `decimals` decimals)."""
    children: dict[int, list[int]] = {}
    for i, j in enumerate(bvh.joints):
        children.setdefault(j.parent, []).append(i)
    out = ["HIERARCHY"]

    def emit(i: int, depth: int) -> None:
        j, pad = bvh.joints[i], "\t" * depth
        out.append(f"{pad}{'ROOT' if j.parent < 0 else 'JOINT'} {j.name}")
        out.append(f"{pad}{{")
        out.append(f"{pad}\tOFFSET {_fmt(j.offset, decimals)}")
        out.append(f"{pad}\tCHANNELS {len(j.channels)} {' '.join(j.channels)}")
        for c in children.get(i, []):
            emit(c, depth + 1)
        if j.end_site is not None:
            site = _fmt(j.end_site, decimals)
            out.extend([f"{pad}\tEnd Site", f"{pad}\t{{", f"{pad}\t\tOFFSET {site}", f"{pad}\t}}"])
        out.append(f"{pad}}}")

    emit(0, 0)
    out += ["MOTION", f"Frames: {bvh.n_frames}", f"Frame Time: {bvh.frame_time:.8f}"]
    rows = np.round(bvh.motion, decimals) + 0.0  # + 0.0 turns -0.0 into 0.0
    out += [" ".join(f"{v:.{decimals}f}" for v in row) for row in rows.tolist()]
    return "\n".join(out) + "\n"


def _fmt(values: Sequence[float], decimals: int) -> str:
    return " ".join(f"{round(v, decimals) + 0.0:.{decimals}f}" for v in values)
