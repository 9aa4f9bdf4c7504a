"""The 59-joint Axis Studio skeleton, its broadcast value layout, and how theta_h is derived."""

from __future__ import annotations

import numpy as np

# Angle convention (documented once, used by the UDP receiver and the replay glove):
#
# * Each joint carries local Euler angles in degrees, BVH style: with rotation order "YXZ" the
#   local rotation is R = Ry(y) @ Rx(x) @ Rz(z) (intrinsic, the order the channels are listed).
#   Any other order is converted to that YXZ decomposition first.
# * In the Axis T-pose the arms point along -X (right) / +X (left), palms down (-Y), the body
#   faces +Z; local joint frames are parallel to the world frame at rest. Then, for the right
#   hand, +z curls a finger toward the palm, +y swings it in the palm plane toward the thumb
#   side (+Z, forward), and x twists it about the hand's long axis.
# * theta_h[f, j] = s * radians(z) of joint j+1 of finger f (Thumb1..3, Index1..3, ...),
#   abduction[f] = s * radians(y) of joint 1, thumb_rotation = radians(x) of Thumb1, with s = +1
#   for the right hand and s = -1 for the left (the mirror across x = 0 flips y and z, not x).
# * The metacarpal joints (RightInHandIndex, ...) are not part of theta_h.

JOINT_NAMES: tuple[str, ...] = (
    "Hips",
    "RightUpLeg", "RightLeg", "RightFoot",
    "LeftUpLeg", "LeftLeg", "LeftFoot",
    "Spine", "Spine1", "Spine2", "Neck", "Neck1", "Head",
    "RightShoulder", "RightArm", "RightForeArm", "RightHand",
    "RightHandThumb1", "RightHandThumb2", "RightHandThumb3",
    "RightInHandIndex", "RightHandIndex1", "RightHandIndex2", "RightHandIndex3",
    "RightInHandMiddle", "RightHandMiddle1", "RightHandMiddle2", "RightHandMiddle3",
    "RightInHandRing", "RightHandRing1", "RightHandRing2", "RightHandRing3",
    "RightInHandPinky", "RightHandPinky1", "RightHandPinky2", "RightHandPinky3",
    "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
    "LeftHandThumb1", "LeftHandThumb2", "LeftHandThumb3",
    "LeftInHandIndex", "LeftHandIndex1", "LeftHandIndex2", "LeftHandIndex3",
    "LeftInHandMiddle", "LeftHandMiddle1", "LeftHandMiddle2", "LeftHandMiddle3",
    "LeftInHandRing", "LeftHandRing1", "LeftHandRing2", "LeftHandRing3",
    "LeftInHandPinky", "LeftHandPinky1", "LeftHandPinky2", "LeftHandPinky3",
)  # fmt: skip
JOINT_COUNT = len(JOINT_NAMES)  # 59

# Indices of joints 1..3 of thumb, index, middle, ring, pinky: right hand 17..35, left +23.
RIGHT_FINGER_JOINTS = np.array(
    [[17, 18, 19], [21, 22, 23], [25, 26, 27], [29, 30, 31], [33, 34, 35]], dtype=np.intp
)
LEFT_FINGER_JOINTS = RIGHT_FINGER_JOINTS + 23
HANDS = ("right", "left")


def _parents() -> tuple[int, ...]:
    idx = {n: i for i, n in enumerate(JOINT_NAMES)}
    parent = {"Hips": -1, "RightUpLeg": 0, "LeftUpLeg": 0, "Spine": 0, "Neck": 9}
    parent.update(RightShoulder=9, LeftShoulder=9)
    for side in ("Right", "Left"):
        hand = idx[f"{side}Hand"]
        parent[f"{side}HandThumb1"] = hand
        for finger in ("Index", "Middle", "Ring", "Pinky"):
            parent[f"{side}InHand{finger}"] = hand
    return tuple(parent.get(n, i - 1) for i, n in enumerate(JOINT_NAMES))


PARENTS: tuple[int, ...] = _parents()


def _t_pose_offsets() -> np.ndarray:
    """Bone offsets from the parent joint in the T-pose, cm (right side; left mirrored in x)."""
    right = {
        "RightUpLeg": (-9.0, 0.0, 0.0), "RightLeg": (0.0, -44.0, 0.0),
        "RightFoot": (0.0, -42.0, 0.0),
        "Spine": (0.0, 10.0, 0.0), "Spine1": (0.0, 12.0, 0.0), "Spine2": (0.0, 12.0, 0.0),
        "Neck": (0.0, 18.0, 0.0), "Neck1": (0.0, 5.0, 0.0), "Head": (0.0, 5.0, 0.0),
        "RightShoulder": (-3.5, 14.0, 0.0), "RightArm": (-15.0, 0.0, 0.0),
        "RightForeArm": (-28.0, 0.0, 0.0), "RightHand": (-25.0, 0.0, 0.0),
        "RightHandThumb1": (-2.5, -0.5, 3.0), "RightHandThumb2": (-3.0, 0.0, 1.5),
        "RightHandThumb3": (-2.5, 0.0, 0.8),
        "RightInHandIndex": (-1.0, 0.0, 1.2), "RightHandIndex1": (-8.0, 0.0, 1.0),
        "RightHandIndex2": (-4.0, 0.0, 0.0), "RightHandIndex3": (-2.5, 0.0, 0.0),
        "RightInHandMiddle": (-1.0, 0.0, 0.3), "RightHandMiddle1": (-8.2, 0.0, 0.2),
        "RightHandMiddle2": (-4.5, 0.0, 0.0), "RightHandMiddle3": (-2.8, 0.0, 0.0),
        "RightInHandRing": (-1.0, 0.0, -0.6), "RightHandRing1": (-7.6, 0.0, -0.6),
        "RightHandRing2": (-4.2, 0.0, 0.0), "RightHandRing3": (-2.6, 0.0, 0.0),
        "RightInHandPinky": (-1.0, 0.0, -1.4), "RightHandPinky1": (-6.8, 0.0, -1.3),
        "RightHandPinky2": (-3.2, 0.0, 0.0), "RightHandPinky3": (-2.1, 0.0, 0.0),
    }  # fmt: skip
    out = np.zeros((JOINT_COUNT, 3))
    for i, name in enumerate(JOINT_NAMES):
        if name in right:
            out[i] = right[name]
        elif name.startswith("Left") and (twin := "Right" + name[4:]) in right:
            out[i] = np.multiply(right[twin], (-1.0, 1.0, 1.0))
    return out


T_POSE_OFFSETS_CM: np.ndarray = _t_pose_offsets()
T_POSE_OFFSETS_CM.setflags(write=False)

# End Site offsets (cm) of the leaf joints, for writing BVH files.
END_SITES_CM: dict[str, tuple[float, float, float]] = {
    "Head": (0.0, 16.0, 0.0),
    "RightFoot": (0.0, -6.0, 14.0),
    "LeftFoot": (0.0, -6.0, 14.0),
    "RightHandThumb3": (-2.0, 0.0, 0.4),
    "RightHandIndex3": (-2.0, 0.0, 0.0),
    "RightHandMiddle3": (-2.2, 0.0, 0.0),
    "RightHandRing3": (-2.0, 0.0, 0.0),
    "RightHandPinky3": (-1.8, 0.0, 0.0),
    "LeftHandThumb3": (2.0, 0.0, 0.4),
    "LeftHandIndex3": (2.0, 0.0, 0.0),
    "LeftHandMiddle3": (2.2, 0.0, 0.0),
    "LeftHandRing3": (2.0, 0.0, 0.0),
    "LeftHandPinky3": (1.8, 0.0, 0.0),
}


def broadcast_value_count(with_disp: bool, with_ref: bool) -> int:
    """Floats per broadcast frame: Hips 6 (+3 rotation, 3 position), others 6 or 3, ref +6."""
    return (6 if with_ref else 0) + (6 * JOINT_COUNT if with_disp else 6 + 3 * (JOINT_COUNT - 1))


def rotation_offsets(with_disp: bool, with_ref: bool) -> np.ndarray:
    """(59,) index of each joint's first rotation value in a broadcast frame.

    Per joint the position (x, y, z) comes first when present, then the 3 rotation angles
    in the configured rotation order. The Hips always carry a position; a reference joint
    (6 values) precedes everything when `with_ref`.
    """
    j = np.arange(JOINT_COUNT)
    per_joint = 6 * j + 3 if with_disp else np.where(j == 0, 3, 6 + 3 * (j - 1))
    return per_joint + (6 if with_ref else 0)


def _axis_matrices(axis: str, angles_rad: np.ndarray) -> np.ndarray:
    c, s = np.cos(angles_rad), np.sin(angles_rad)
    m = np.zeros(angles_rad.shape + (3, 3))
    i = "XYZ".index(axis)
    a, b = [k for k in range(3) if k != i]
    m[..., i, i] = 1.0
    m[..., a, a] = c
    m[..., b, b] = c
    sign = 1.0 if axis != "Y" else -1.0  # Ry has +sin at (0, 2)
    m[..., a, b] = -s * sign
    m[..., b, a] = s * sign
    return m


def to_yxz(euler_deg: np.ndarray, order: str) -> np.ndarray:
    """Convert (..., 3) Euler angles (deg, in channel `order`) to the (y, x, z) decomposition."""
    order = order.upper()
    if sorted(order) != ["X", "Y", "Z"]:
        raise ValueError(f"rotation order must be a permutation of XYZ, got {order!r}")
    angles = np.asarray(euler_deg, dtype=np.float64)
    if order == "YXZ":
        return angles
    rad = np.radians(angles)
    r = _axis_matrices(order[0], rad[..., 0])
    r = r @ _axis_matrices(order[1], rad[..., 1]) @ _axis_matrices(order[2], rad[..., 2])
    x = np.arcsin(np.clip(-r[..., 1, 2], -1.0, 1.0))
    y = np.arctan2(r[..., 0, 2], r[..., 2, 2])
    z = np.arctan2(r[..., 1, 0], r[..., 1, 1])
    return np.asarray(np.degrees(np.stack([y, x, z], axis=-1)), dtype=np.float64)


def hand_angles(
    finger_euler_deg: np.ndarray, order: str = "YXZ", hand: str = "right"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(..., 5, 3, 3) Euler angles (deg) of joints 1..3 per finger -> theta_h, abduction, rotation.

    Returns theta_h (..., 5, 3), abduction (..., 5) and thumb_rotation (...), all in rad,
    as defined by the angle convention at the top of this module. The last input axis is in
    channel `order`.
    """
    if hand not in HANDS:
        raise ValueError(f"hand must be one of {HANDS}, got {hand!r}")
    yxz = np.radians(to_yxz(finger_euler_deg, order))
    s = 1.0 if hand == "right" else -1.0
    return s * yxz[..., 2], s * yxz[..., :, 0, 0], yxz[..., 0, 0, 1]


def finger_joints(hand: str) -> np.ndarray:
    """(5, 3) joint indices of joints 1..3 of thumb..pinky for `hand`."""
    if hand not in HANDS:
        raise ValueError(f"hand must be one of {HANDS}, got {hand!r}")
    return RIGHT_FINGER_JOINTS if hand == "right" else LEFT_FINGER_JOINTS
