"""Per-frame cost of our finger lookup (eq. 4) against dex-retargeting on the same glove stream.

Usage: python benchmarks/dex_retargeting_compare.py [--repeats N] [--frames N] [--json PATH]

Both sides see the frames of the shipped demo recording (assets/glove/demo_right_hand.bvh):

* ours: mapping.finger_lut.map_glove_to_pulses with the default tables
  (mapping.default_lut.default_lookup), hysteresis 0.02 rad, the MappingState carried from
  frame to frame. Timed from the GloveFrame's angles to the 7 pulses.
* dex: dex-retargeting's vector retargeting (SeqRetargeting.retarget, nlopt SLSQP with a torch
  Huber loss on pinocchio forward kinematics) onto our own hand, assets/hand/dhand5st.urdf
  (17 revolute joints, all optimised), in a temporary copy that only adds fixed frames: `wrist`
  at the proximal edge of the palm and `<finger>_tip` at the end of each distal phalanx (the
  URDF has no tip links). Ten vectors from the wrist, as in dex-retargeting's own Shadow-hand
  teleoperation config: to the five tips and to the five `<finger>_middle` link origins
  (thumb MCP, finger PIP), scaling 1.0 (the hand has human dimensions), low-pass alpha 0.2.
  Only retarget() is timed: the human keypoints and the target vectors are computed
  beforehand, so the comparison favours dex.

Human keypoints (`glove_keypoints`): the 21-point MediaPipe layout (0 wrist; thumb 1 CMC, 2 MCP,
3 IP, 4 tip; then MCP, PIP, DIP, tip of index 5-8, middle 9-12, ring 13-16, pinky 17-20) by
forward kinematics of the glove angles on the Axis skeleton's right-hand bones (from the BVH
HIERARCHY, or drivers/glove/axis_skeleton.py). Each finger is a chain of three joints with the
BVH convention of axis_skeleton.py: joint 1 turns by R = Ry(abduction) Rx(rotation) Rz(theta1)
(rotation = thumb_rotation for the thumb, 0 for the others), joints 2 and 3 by Rz(theta2) and
Rz(theta3), i.e. planar flexion plus the spread of joint 1. The wrist is fixed (identity) and
the metacarpal joints (RightInHand*) stay at rest. The points are returned in metres in the
robot's palm frame (+y wrist -> fingers, +x towards the thumb, +z out of the palm), the frame
the robot's link positions are in, so no extra operator-to-robot rotation is needed.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from drivers.glove import bvh_file  # noqa: E402
from drivers.glove.axis_skeleton import (  # noqa: E402
    END_SITES_CM,
    JOINT_NAMES,
    PARENTS,
    T_POSE_OFFSETS_CM,
    hand_angles,
)
from drivers.glove.glove import GloveFrame  # noqa: E402
from drivers.glove.sim_glove import finger_euler_from_bvh  # noqa: E402
from mapping.default_lut import default_lookup  # noqa: E402
from mapping.finger_lut import FingerLookup, MappingState, map_glove_to_pulses  # noqa: E402
from sim.hand_spec import FINGERS, PALM  # noqa: E402

logger = logging.getLogger("dex_retargeting_compare")

HAND_URDF = Path(__file__).resolve().parents[1] / "assets" / "hand" / "dhand5st.urdf"
HYSTERESIS = 0.02  # rad, for our mapping
WARMUP_FRAMES = 50
LOW_PASS_ALPHA = 0.2
TIMING_NOTE = (
    "ours timed from the glove angles (GloveFrame -> 7 pulses); dex timed on retarget() only, "
    "from precomputed keypoints and target vectors (favours dex)"
)

# MediaPipe layout: keypoint 1 + 4 f + j is joint j (0..2) of finger f, 4 + 4 f its tip.
TIP_KEYPOINTS = (4, 8, 12, 16, 20)
MIDDLE_KEYPOINTS = (2, 6, 10, 14, 18)  # thumb MCP, finger PIP: origins of <finger>_middle

# Axis frame (finger along -X, palm down -Y, thumb side +Z) -> the robot's palm frame.
AXIS_TO_PALM = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
_AXIS_FINGERS = ("Thumb", "Index", "Middle", "Ring", "Pinky")


@dataclass(frozen=True, eq=False)
class HandSkeleton:
    """Right-hand bones in the Axis T-pose frame, m.

    bases: (5, 3) joint 1 of each finger relative to the wrist (RightHand joint).
    bones: (5, 3, 3) vector from joint 1 to 2, 2 to 3 and 3 to the tip, each in the frame of the
        joint it starts from (= the hand frame at rest).
    """

    bases: np.ndarray
    bones: np.ndarray

    @classmethod
    def from_offsets(
        cls,
        offsets: Mapping[str, tuple[str | None, Sequence[float]]],
        end_sites: Mapping[str, Sequence[float]],
    ) -> HandSkeleton:
        """From joint name -> (parent name, offset cm) and the finger-tip End Sites (cm)."""
        bases, bones = np.zeros((5, 3)), np.zeros((5, 3, 3))
        for f, finger in enumerate(_AXIS_FINGERS):
            names = [f"RightHand{finger}{k}" for k in (1, 2, 3)]
            name: str | None = names[0]
            while name is not None and name != "RightHand":
                parent, offset = offsets[name]
                bases[f] += offset
                name = parent
            if name is None:
                raise ValueError(f"{names[0]} does not descend from RightHand")
            bones[f, 0] = offsets[names[1]][1]
            bones[f, 1] = offsets[names[2]][1]
            bones[f, 2] = end_sites[names[2]]
        return cls(bases=bases * 0.01, bones=bones * 0.01)

    @classmethod
    def axis_default(cls) -> HandSkeleton:
        """The T-pose bones of drivers/glove/axis_skeleton.py."""
        offsets = {
            n: (JOINT_NAMES[p] if p >= 0 else None, tuple(T_POSE_OFFSETS_CM[i]))
            for i, (n, p) in enumerate(zip(JOINT_NAMES, PARENTS, strict=True))
        }
        return cls.from_offsets(offsets, END_SITES_CM)

    @classmethod
    def from_bvh(cls, bvh: bvh_file.BvhFile) -> HandSkeleton:
        """The bones of a BVH file's HIERARCHY (right hand)."""
        offsets = {
            j.name: (bvh.joints[j.parent].name if j.parent >= 0 else None, j.offset)
            for j in bvh.joints
        }
        ends = {j.name: j.end_site for j in bvh.joints if j.end_site is not None}
        return cls.from_offsets(offsets, ends)


def _rot(axis: int, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    a, b = [k for k in range(3) if k != axis]
    m = np.eye(3)
    m[a, a] = m[b, b] = c
    m[a, b], m[b, a] = (-s, s) if axis != 1 else (s, -s)
    return m


def glove_keypoints(frame: GloveFrame, skeleton: HandSkeleton | None = None) -> np.ndarray:
    """(21, 3) MediaPipe-layout human keypoints (m, palm frame) of `frame` (module docstring)."""
    sk = skeleton or _DEFAULT_SKELETON
    theta = np.asarray(frame.theta_h, dtype=np.float64)
    abduction = np.asarray(frame.abduction, dtype=np.float64)
    points = np.zeros((21, 3))
    for f in range(5):
        twist = frame.thumb_rotation if f == 0 else 0.0
        r = _rot(1, abduction[f]) @ _rot(0, twist) @ _rot(2, theta[f, 0])
        p = sk.bases[f].copy()
        points[1 + 4 * f] = p
        for j in range(3):
            p = p + r @ sk.bones[f, j]
            points[2 + 4 * f + j] = p
            if j < 2:
                r = r @ _rot(2, theta[f, j + 1])
    return points @ AXIS_TO_PALM.T


_DEFAULT_SKELETON = HandSkeleton.axis_default()


def demo_frames(path: str | Path | None = None) -> tuple[list[GloveFrame], HandSkeleton]:
    """GloveFrames of a BVH recording (default: the shipped demo) and its hand skeleton."""
    bvh = bvh_file.read(path or bvh_file.default_demo_bvh_path())
    euler, order = finger_euler_from_bvh(bvh, "right")
    theta, abduction, rotation = hand_angles(euler, order, "right")
    frames = [
        GloveFrame(theta[i], abduction[i], float(rotation[i]), i, i * bvh.frame_time)
        for i in range(bvh.n_frames)
    ]
    return frames, HandSkeleton.from_bvh(bvh)


def tip_urdf_text(urdf_text: str) -> str:
    """Our hand URDF plus fixed frames `wrist` (palm) and `<finger>_tip` (distal phalanx end)."""
    robot = ET.fromstring(urdf_text)

    def add_frame(name: str, parent: str, xyz: tuple[float, float, float]) -> None:
        ET.SubElement(robot, "link", name=name)
        joint = ET.SubElement(robot, "joint", name=f"{name}_fixed", type="fixed")
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=name)
        ET.SubElement(joint, "origin", xyz=" ".join(f"{v:g}" for v in xyz), rpy="0 0 0")

    add_frame("wrist", "palm", (0.0, -PALM.length / 2, 0.0))
    for finger in FINGERS:
        tip = (0.0, finger.phalanges[2].length, 0.0)
        add_frame(f"{finger.name}_tip", f"{finger.name}_distal", tip)
    return ET.tostring(robot, encoding="unicode")


def _dex_modules() -> tuple[Any, str] | str:
    """(RetargetingConfig, version), or the reason dex-retargeting cannot be used."""
    try:
        from dex_retargeting.retargeting_config import RetargetingConfig
    except (ImportError, OSError) as e:  # its __init__ raises ImportError without torch
        return str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    try:
        version = metadata.version("dex-retargeting")
    except metadata.PackageNotFoundError:
        version = "unknown"
    return RetargetingConfig, version


def _dex_targets() -> tuple[list[str], list[str], np.ndarray]:
    names = [f.name for f in FINGERS]
    tasks = [f"{n}_tip" for n in names] + [f"{n}_middle" for n in names]
    indices = np.array([[0] * len(tasks), list(TIP_KEYPOINTS + MIDDLE_KEYPOINTS)])
    return ["wrist"] * len(tasks), tasks, indices


def build_dex_retargeting(config_cls: Any) -> Any:
    """A dex-retargeting SeqRetargeting (vector) onto our hand with the added tip frames."""
    origins, tasks, indices = _dex_targets()
    with tempfile.TemporaryDirectory(prefix="atconsole-dex-") as tmp:
        urdf = Path(tmp) / HAND_URDF.name
        urdf.write_text(tip_urdf_text(HAND_URDF.read_text(encoding="utf-8")), encoding="utf-8")
        config = config_cls(
            type="vector",
            urdf_path=str(urdf),
            target_origin_link_names=origins,
            target_task_link_names=tasks,
            target_link_human_indices=indices,
            scaling_factor=1.0,
            low_pass_alpha=LOW_PASS_ALPHA,
        )
        # build() writes its own copy of the URDF into a fresh tempfile.mkdtemp() and leaves it:
        # point that at our directory so it goes with it (the model is loaded into memory)
        saved, tempfile.tempdir = tempfile.tempdir, tmp
        try:
            return config.build()
        finally:
            tempfile.tempdir = saved


def _percentiles_us(samples_ns: Sequence[int]) -> tuple[float, float, float]:
    us = np.asarray(samples_ns, dtype=np.float64) / 1e3
    return float(np.percentile(us, 50)), float(np.percentile(us, 99)), float(us.mean())


def _time_ours(frames: Sequence[GloveFrame], lookup: FingerLookup, repeats: int) -> list[int]:
    state: MappingState | None = None
    for frame in frames[:WARMUP_FRAMES]:
        _, state = map_glove_to_pulses(lookup, frame, state, HYSTERESIS)
    samples: list[int] = []
    clock = time.perf_counter_ns
    for _ in range(repeats):
        state = None
        for frame in frames:
            t0 = clock()
            _, state = map_glove_to_pulses(lookup, frame, state, HYSTERESIS)
            samples.append(clock() - t0)
    return samples


def _time_dex(retargeting: Any, targets: np.ndarray, repeats: int) -> tuple[list[int], float]:
    for ref in targets[:WARMUP_FRAMES]:
        retargeting.retarget(ref)
    samples: list[int] = []
    evals = 0
    clock = time.perf_counter_ns
    for _ in range(repeats):
        retargeting.reset()
        for ref in targets:
            t0 = clock()
            retargeting.retarget(ref)
            samples.append(clock() - t0)
            evals += retargeting.optimizer.opt.get_numevals()
    return samples, evals / max(len(samples), 1)


def compare(
    frames: Sequence[GloveFrame],
    lookup: FingerLookup,
    repeats: int = 1,
    skeleton: HandSkeleton | None = None,
) -> dict[str, float | str]:
    """Per-frame cost (us) of our lookup and of dex-retargeting on `frames`, `repeats` passes.

    Returns ours_p50_us, ours_p99_us, dex_p50_us, dex_p99_us, ratio_p50 (dex / ours), the
    dex-retargeting version and the hand/config used (plus means, counts and a note), or
    {"dex_retargeting": "not installed: <reason>"} when dex-retargeting cannot be imported.
    """
    if not frames:
        raise ValueError("compare() needs at least one glove frame")
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    dex = _dex_modules()
    if isinstance(dex, str):
        return {"dex_retargeting": f"not installed: {dex}"}
    config_cls, version = dex
    import torch  # present: dex-retargeting imported

    origins, _, indices = _dex_targets()
    keypoints = np.stack([glove_keypoints(f, skeleton) for f in frames])
    targets = keypoints[:, indices[1], :] - keypoints[:, indices[0], :]  # (N, 10, 3)

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # tiny tensors; one thread, and the machine is shared
    try:
        retargeting = build_dex_retargeting(config_cls)
        dex_ns, evals = _time_dex(retargeting, targets, repeats)
    finally:
        torch.set_num_threads(threads)
    ours_ns = _time_ours(frames, lookup, repeats)

    ours_p50, ours_p99, ours_mean = _percentiles_us(ours_ns)
    dex_p50, dex_p99, dex_mean = _percentiles_us(dex_ns)
    return {
        "ours_p50_us": ours_p50,
        "ours_p99_us": ours_p99,
        "ours_mean_us": ours_mean,
        "dex_p50_us": dex_p50,
        "dex_p99_us": dex_p99,
        "dex_mean_us": dex_mean,
        "ratio_p50": dex_p50 / ours_p50,
        "ratio_p99": dex_p99 / ours_p99,
        "frames": float(len(frames)),
        "repeats": float(repeats),
        "dex_objective_evals_per_frame": evals,
        "dex_retargeting_version": version,
        "dex_hand": (
            f"{HAND_URDF.name} (17 joints) + fixed wrist/<finger>_tip frames; vector "
            f"retargeting, {len(origins)} wrist vectors (5 tips, 5 <finger>_middle), "
            f"scaling 1.0, low_pass_alpha {LOW_PASS_ALPHA}, torch {torch.__version__} 1 thread"
        ),
        "ours": f"map_glove_to_pulses, default lookup, hysteresis {HYSTERESIS} rad",
        "timing_note": TIMING_NOTE,
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Run compare() on the demo recording; print the figures, optionally write them as JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bvh", type=Path, default=None, help="BVH recording (default: demo)")
    parser.add_argument("--frames", type=int, default=0, help="use only the first N frames")
    parser.add_argument("--repeats", type=int, default=1, help="passes over the frames")
    parser.add_argument("--json", type=Path, default=None, help="write the figures here")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    frames, skeleton = demo_frames(args.bvh)
    if args.frames > 0:
        frames = frames[: args.frames]
    figures = compare(frames, default_lookup(), repeats=args.repeats, skeleton=skeleton)
    width = max(len(k) for k in figures)
    for key, value in figures.items():
        text = f"{value:.2f}" if isinstance(value, float) else value
        print(f"{key:<{width}}  {text}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
