"""Rigid transforms (4x4 SE(3) matrices): construction, inversion, quaternion and PyBullet
conversions (the T_map of section III-C, built on these, is mapping/frames.py).

Convention (docs/conventions.md): `a_T_b` is a 4x4 float64 matrix that maps homogeneous points
expressed in frame b into frame a; quaternions are (w, x, y, z); positions are in metres.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

Matrix4 = NDArray[np.float64]


def se3(rotation: ArrayLike | None = None, translation: ArrayLike | None = None) -> Matrix4:
    """4x4 transform from a 3x3 rotation matrix and a translation (m)."""
    transform = np.eye(4)
    if rotation is not None:
        transform[:3, :3] = np.asarray(rotation, dtype=np.float64).reshape(3, 3)
    if translation is not None:
        transform[:3, 3] = np.asarray(translation, dtype=np.float64).reshape(3)
    return transform


def se3_from_wxyz_position(wxyz: ArrayLike, position: ArrayLike) -> Matrix4:
    """4x4 transform from a (w, x, y, z) quaternion and a position (m)."""
    w, x, y, z = np.asarray(wxyz, dtype=np.float64).reshape(4)
    return se3(Rotation.from_quat([x, y, z, w]).as_matrix(), position)


def wxyz_position_from_se3(transform: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(w, x, y, z) quaternion with w >= 0, and position (m), of a 4x4 transform."""
    matrix = np.asarray(transform, dtype=np.float64)
    x, y, z, w = Rotation.from_matrix(matrix[:3, :3]).as_quat()
    wxyz = np.array([w, x, y, z])
    if wxyz[0] < 0:
        wxyz = -wxyz
    return wxyz, matrix[:3, 3].copy()


def xyzw_from_wxyz(wxyz: ArrayLike) -> tuple[float, float, float, float]:
    """PyBullet's (x, y, z, w) order from a (w, x, y, z) quaternion."""
    w, x, y, z = (float(v) for v in np.asarray(wxyz).reshape(4))
    return (x, y, z, w)


def se3_from_pybullet(position: ArrayLike, xyzw: ArrayLike) -> Matrix4:
    """4x4 transform from PyBullet's position and (x, y, z, w) quaternion."""
    return se3(Rotation.from_quat(np.asarray(xyzw, dtype=np.float64)).as_matrix(), position)


def quaternion_xyzw_from_rotation(rotation: ArrayLike) -> list[float]:
    """(x, y, z, w) unit quaternion of a rotation matrix (Shepperd's method; cheap for one)."""
    m = np.asarray(rotation, dtype=np.float64)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    norm = math.sqrt(sum(v * v for v in q))
    return [float(v) / norm for v in q]


def pybullet_from_se3(transform: ArrayLike) -> tuple[list[float], list[float]]:
    """PyBullet's (position, (x, y, z, w) quaternion) of a 4x4 transform."""
    matrix = np.asarray(transform, dtype=np.float64)
    return matrix[:3, 3].tolist(), quaternion_xyzw_from_rotation(matrix[:3, :3])


def invert(transform: ArrayLike) -> Matrix4:
    """Inverse of a rigid transform (exact for SE(3): R^T, -R^T t)."""
    matrix = np.asarray(transform, dtype=np.float64)
    rotation_t = matrix[:3, :3].T
    return se3(rotation_t, -rotation_t @ matrix[:3, 3])


def transform_points(a_T_b: ArrayLike, points_b: ArrayLike) -> NDArray[np.float64]:
    """Points (N, 3) in frame b expressed in frame a."""
    matrix = np.asarray(a_T_b, dtype=np.float64)
    points = np.asarray(points_b, dtype=np.float64).reshape(-1, 3)
    return points @ matrix[:3, :3].T + matrix[:3, 3]


def rotation_angle_between(a_T_b: ArrayLike, a_T_c: ArrayLike) -> float:
    """Angle (rad, in [0, pi]) of the relative rotation between two poses."""
    relative = np.asarray(a_T_b)[:3, :3].T @ np.asarray(a_T_c)[:3, :3]
    cos_angle = (np.trace(relative) - 1.0) / 2.0
    return float(np.arccos(np.clip(cos_angle, -1.0, 1.0)))


def is_rigid_transform(transform: ArrayLike, atol: float = 1e-6) -> bool:
    """True if `transform` is a finite 4x4 matrix with an orthonormal, right-handed rotation."""
    matrix = np.asarray(transform, dtype=np.float64)
    if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
        return False
    rotation = matrix[:3, :3]
    return bool(
        np.allclose(rotation.T @ rotation, np.eye(3), atol=atol)
        and np.isclose(np.linalg.det(rotation), 1.0, atol=atol)
        and np.allclose(matrix[3], [0.0, 0.0, 0.0, 1.0], atol=atol)
    )


__all__ = [
    "Matrix4",
    "invert",
    "is_rigid_transform",
    "pybullet_from_se3",
    "quaternion_xyzw_from_rotation",
    "rotation_angle_between",
    "se3",
    "se3_from_pybullet",
    "se3_from_wxyz_position",
    "transform_points",
    "wxyz_position_from_se3",
    "xyzw_from_wxyz",
]
