"""6D wrist pose in the camera frame from one hand's landmarks: palm points, SQPnP, LM refinement.

Frames (docs/conventions.md; docs/wrist_tracking.md):

- **camera**: OpenCV's optical frame: origin at the centre of projection, +x right in the
  image, +y down, +z along the optical axis away from the camera.
- **wrist**: origin at landmark 0 (the wrist); +y from the wrist towards the middle finger's MCP
  joint (landmark 9); +x from the pinky's MCP (17) towards the index finger's MCP (5), made
  orthogonal to +y; +z = x cross y. For a right hand that is the robot's palm convention (+x
  towards the thumb, +z out of the palm); for a left hand +z points out of the back of the hand.
  The axes are fixed to the hand as MediaPipe's metric world landmarks model it.

`solve_wrist_pose` expresses the palm landmarks (0, 1, 5, 9, 13, 17) in the wrist frame, fits
`camera_T_wrist` to their image positions with cv2.solvePnP(SOLVEPNP_SQPNP), refines it with
cv2.solvePnPRefineLM, and rejects non-finite or badly fitting results. Depth comes from the hand
size of the world landmarks and the focal length: use calibrated intrinsics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from drivers.camera.camera import load_cv2
from sim.transforms import Matrix4, invert, se3, transform_points

PALM_LANDMARKS: tuple[int, ...] = (0, 1, 5, 9, 13, 17)
"""The landmarks that move rigidly with the palm: wrist, thumb CMC and the four finger MCPs."""

WRIST, INDEX_MCP, MIDDLE_MCP, PINKY_MCP = 0, 5, 9, 17


@dataclass(frozen=True, eq=False)
class WristPoseEstimate:
    """The result of a PnP fit.

    camera_T_wrist: (4, 4) float64, or None when rejected.
    reprojection_error_px: RMS distance between the image points and the reprojected model
        points (px); inf when no pose was found.
    rejection: None when accepted, otherwise "non_finite", "degenerate_palm", "pnp_failed",
        "behind_camera" or "reprojection_error".
    """

    camera_T_wrist: Matrix4 | None
    reprojection_error_px: float
    rejection: str | None = None

    @property
    def ok(self) -> bool:
        return self.rejection is None


def world_T_wrist(world_landmarks: ArrayLike) -> Matrix4 | None:
    """The wrist frame in MediaPipe's world landmark frame, from (21, 3) landmarks in m.

    None when the wrist, index, middle and pinky MCPs are (nearly) collinear.
    """
    points = np.asarray(world_landmarks, dtype=np.float64)
    origin = points[WRIST]
    y = points[MIDDLE_MCP] - origin
    across = points[INDEX_MCP] - points[PINKY_MCP]
    y_norm = np.linalg.norm(y)
    if y_norm < 1e-4:
        return None
    y /= y_norm
    x = across - np.dot(across, y) * y
    x_norm = np.linalg.norm(x)
    if x_norm < 1e-4:
        return None
    x /= x_norm
    return se3(np.column_stack([x, y, np.cross(x, y)]), origin)


def reprojection_rms(
    camera_T_object: ArrayLike,
    object_points: ArrayLike,
    image_points: ArrayLike,
    camera_matrix: ArrayLike,
    dist_coeffs: ArrayLike,
) -> float:
    """RMS reprojection error (px) of (N, 3) object points against (N, 2) image points."""
    cv2 = load_cv2()
    pose = np.asarray(camera_T_object, dtype=np.float64)
    rvec, _ = cv2.Rodrigues(pose[:3, :3])
    projected, _ = cv2.projectPoints(
        np.asarray(object_points, dtype=np.float64).reshape(-1, 1, 3),
        rvec,
        pose[:3, 3].copy(),
        np.asarray(camera_matrix, dtype=np.float64),
        np.asarray(dist_coeffs, dtype=np.float64),
    )
    residual = projected.reshape(-1, 2) - np.asarray(image_points, dtype=np.float64).reshape(-1, 2)
    return float(np.sqrt(np.mean(np.sum(residual**2, axis=1))))


def solve_pose(
    object_points: ArrayLike,
    image_points: ArrayLike,
    camera_matrix: ArrayLike,
    dist_coeffs: ArrayLike,
) -> tuple[Matrix4, float] | None:
    """camera_T_object and its RMS reprojection error (px) from N >= 3 correspondences.

    object_points: (N, 3) in m in the object frame; image_points: (N, 2) in px. SQPnP, then
    Levenberg-Marquardt refinement. None when OpenCV finds no solution.
    """
    cv2 = load_cv2()
    obj = np.ascontiguousarray(object_points, dtype=np.float64).reshape(-1, 1, 3)
    img = np.ascontiguousarray(image_points, dtype=np.float64).reshape(-1, 1, 2)
    k = np.asarray(camera_matrix, dtype=np.float64)
    dist = np.asarray(dist_coeffs, dtype=np.float64)
    try:
        ok, rvec, tvec = cv2.solvePnP(obj, img, k, dist, flags=cv2.SOLVEPNP_SQPNP)
        if not ok:
            return None
        rvec, tvec = cv2.solvePnPRefineLM(obj, img, k, dist, rvec, tvec)
    except cv2.error:
        return None
    pose = se3(cv2.Rodrigues(rvec)[0], tvec.reshape(3))
    if not np.all(np.isfinite(pose)):
        return None
    return pose, reprojection_rms(pose, obj, img, k, dist)


def solve_wrist_pose(
    world_landmarks: ArrayLike,
    image_px: ArrayLike,
    camera_matrix: ArrayLike,
    dist_coeffs: ArrayLike,
    max_reprojection_error_px: float = 10.0,
) -> WristPoseEstimate:
    """camera_T_wrist from (21, 3) world landmarks (m) and (21, 2) image landmarks (px)."""
    world = np.asarray(world_landmarks, dtype=np.float64)
    pixels = np.asarray(image_px, dtype=np.float64)
    if world.shape != (21, 3) or pixels.shape != (21, 2):
        raise ValueError(
            f"need (21, 3) world and (21, 2) image landmarks, got {world.shape}, {pixels.shape}"
        )
    palm = list(PALM_LANDMARKS)
    if not (np.all(np.isfinite(world[palm])) and np.all(np.isfinite(pixels[palm]))):
        return WristPoseEstimate(None, float("inf"), "non_finite")
    frame = world_T_wrist(world)
    if frame is None:
        return WristPoseEstimate(None, float("inf"), "degenerate_palm")
    object_points = transform_points(invert(frame), world[palm])
    solved = solve_pose(object_points, pixels[palm], camera_matrix, dist_coeffs)
    if solved is None:
        return WristPoseEstimate(None, float("inf"), "pnp_failed")
    pose, rms = solved
    if not np.isfinite(rms):
        return WristPoseEstimate(None, float("inf"), "non_finite")
    if pose[2, 3] <= 0.0:
        return WristPoseEstimate(None, rms, "behind_camera")
    if rms > max_reprojection_error_px:
        return WristPoseEstimate(None, rms, "reprojection_error")
    return WristPoseEstimate(pose, rms)


__all__ = [
    "PALM_LANDMARKS",
    "WristPoseEstimate",
    "reprojection_rms",
    "solve_pose",
    "solve_wrist_pose",
    "world_T_wrist",
]
