"""Generate the demo glove recording: open hand, fist, then each finger curled in turn (120 Hz)."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from drivers.glove.axis_skeleton import (
    END_SITES_CM,
    JOINT_NAMES,
    PARENTS,
    RIGHT_FINGER_JOINTS,
    T_POSE_OFFSETS_CM,
)
from drivers.glove.bvh_file import BvhFile, BvhJoint, default_demo_bvh_path, format_bvh

logger = logging.getLogger(__name__)

FRAME_RATE_HZ = 120.0
DEFAULT_SEED = 7
NOISE_DEG = 0.15  # white sensor noise on every hand rotation channel, deg (1 sigma)
HIPS_HEIGHT_CM = 98.5
_ROT = ("Yrotation", "Xrotation", "Zrotation")


def _pose(flex: ArrayLike, abduction: np.ndarray, thumb_rotation: float) -> np.ndarray:
    """Pack a hand pose (deg) into a flat vector: flex (5, 3), abduction (5,), thumb rotation."""
    return np.concatenate([np.asarray(flex, float).ravel(), abduction, [thumb_rotation]])


OPEN = _pose(
    [[10, 5, 5], [5, 5, 3], [5, 5, 3], [5, 5, 3], [5, 5, 3]], np.array([15, 4, 0, -3, -6.0]), 0.0
)
FIST = _pose([[25, 40, 45]] + [[80, 95, 60]] * 4, np.array([-5, 0, 0, 0, 0.0]), 30.0)
CURLS = {
    0: ([30, 45, 50], -10.0, 40.0),  # thumb: flex, abduction, opposition rotation
    1: ([75, 90, 55], 0.0, 0.0),
    2: ([75, 90, 55], 0.0, 0.0),
    3: ([75, 90, 55], 0.0, 0.0),
    4: ([75, 90, 55], 0.0, 0.0),
}


def _curl(finger: int) -> np.ndarray:
    flex, abd, rot = CURLS[finger]
    pose = OPEN.copy()
    pose[3 * finger : 3 * finger + 3] = flex
    pose[15 + finger] = abd
    if finger == 0:
        pose[20] = rot
    return pose


def script() -> list[tuple[np.ndarray, float, float]]:
    """(target pose, transition s, hold s) segments of the recording, starting from OPEN."""
    steps = [(OPEN, 0.0, 1.0), (FIST, 1.0, 0.6), (OPEN, 1.0, 0.4)]
    for finger in range(5):
        steps += [(_curl(finger), 0.7, 0.3), (OPEN, 0.7, 0.3)]
    return steps + [(OPEN, 0.0, 0.5)]


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile 10t^3 - 15t^4 + 6t^5 on [0, 1]."""
    t = np.clip(np.asarray(tau, dtype=np.float64), 0.0, 1.0)
    return t**3 * (10.0 + t * (-15.0 + 6.0 * t))


def pose_trajectory(rate_hz: float = FRAME_RATE_HZ) -> np.ndarray:
    """(frames, 21) noiseless hand poses (deg) following `script()`."""
    poses = []
    current = OPEN
    for target, move_s, hold_s in script():
        n_move = round(move_s * rate_hz)
        if n_move:
            s = min_jerk((np.arange(1, n_move + 1)) / n_move)[:, None]
            poses.append(current + s * (target - current))
        poses.append(np.repeat(target[None, :], round(hold_s * rate_hz), axis=0))
        current = target
    return np.concatenate(poses)


def _xyz(row: np.ndarray) -> tuple[float, float, float]:
    return float(row[0]), float(row[1]), float(row[2])


def generate(seed: int = DEFAULT_SEED, rate_hz: float = FRAME_RATE_HZ) -> BvhFile:
    """The demo recording of the 59-joint Axis skeleton (Hips 6 channels, others YXZ)."""
    rng = np.random.default_rng(seed)
    poses = pose_trajectory(rate_hz)
    n = len(poses)
    t = np.arange(n) / rate_hz
    channels = [("Xposition", "Yposition", "Zposition") + _ROT] + [_ROT] * (len(JOINT_NAMES) - 1)
    motion = np.zeros((n, 6 + 3 * (len(JOINT_NAMES) - 1)))
    motion[:, 1] = HIPS_HEIGHT_CM
    motion[:, 0:3] += rng.normal(0.0, 0.05, (n, 3))  # standing still, cm
    col = {j: 6 + 3 * (j - 1) for j in range(1, len(JOINT_NAMES))}  # Y X Z of joint j
    for j in (7, 8, 9, 10, 12):  # slight breathing sway of spine and head, deg
        motion[:, col[j] + 1] = 0.8 * np.sin(2 * np.pi * 0.25 * t + j)
    hand = JOINT_NAMES.index("RightHand")
    motion[:, col[hand] + 2] = 3.0 * np.sin(2 * np.pi * 0.3 * t)  # wrist wobble
    motion[:, col[hand]] = 2.0 * np.sin(2 * np.pi * 0.17 * t + 1.0)
    for f in range(5):
        for k in range(3):
            motion[:, col[int(RIGHT_FINGER_JOINTS[f, k])] + 2] = poses[:, 3 * f + k]
        motion[:, col[int(RIGHT_FINGER_JOINTS[f, 0])]] = poses[:, 15 + f]
    motion[:, col[int(RIGHT_FINGER_JOINTS[0, 0])] + 1] = poses[:, 20]
    hand_cols = [col[j] + k for j in range(hand, hand + 20) for k in range(3)]
    motion[:, hand_cols] += rng.normal(0.0, NOISE_DEG, (n, len(hand_cols)))
    joints = tuple(
        BvhJoint(
            name=name,
            parent=PARENTS[i],
            offset=_xyz(T_POSE_OFFSETS_CM[i]),
            channels=channels[i],
            end_site=END_SITES_CM.get(name),
        )
        for i, name in enumerate(JOINT_NAMES)
    )
    motion.setflags(write=False)
    return BvhFile(joints=joints, frame_time=1.0 / rate_hz, motion=motion)


def main(argv: list[str] | None = None) -> int:
    """Write the demo recording (default: the committed asset path)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=default_demo_bvh_path())
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED)
    args = parser.parse_args(argv)
    if not logging.getLogger().handlers:
        logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    bvh = generate(args.seed)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(format_bvh(bvh), encoding="utf-8")
    logger.info("wrote %s: %d frames at %.0f Hz", args.out, bvh.n_frames, bvh.frame_rate)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
