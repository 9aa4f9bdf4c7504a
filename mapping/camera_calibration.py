"""Camera calibration from checkerboard views: OpenCV corner detection and calibrateCamera."""

from __future__ import annotations

import logging
import re
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from drivers.camera.camera import load_cv2
from mapping.camera_intrinsics import CameraIntrinsics
from mapping.errors import CameraCalibrationError

logger = logging.getLogger(__name__)

MIN_VIEWS = 5
"""Fewest board views calibrate() accepts (OpenCV needs 3; fewer than ~10 is already weak)."""


@dataclass(frozen=True)
class Checkerboard:
    """A flat checkerboard: `cols` x `rows` inner corners (where four squares meet; a board of
    10 x 7 squares has 9 x 6) and the square's side `square_m` in m."""

    cols: int
    rows: int
    square_m: float

    def __post_init__(self) -> None:
        if self.cols < 3 or self.rows < 3:
            raise CameraCalibrationError(
                f"board needs at least 3x3 inner corners, got {self.cols}x{self.rows}"
            )
        if not 0 < self.square_m < 1:
            raise CameraCalibrationError(f"square size must be in (0, 1) m, got {self.square_m} m")

    @classmethod
    def parse(cls, spec: str, square_mm: float) -> Checkerboard:
        """From "COLSxROWS" (inner corners) and the square side in mm."""
        match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", spec)
        if match is None:
            raise CameraCalibrationError(
                f"board must be COLSxROWS inner corners (e.g. 9x6), got {spec!r}"
            )
        return cls(int(match[1]), int(match[2]), square_mm / 1000.0)

    @property
    def pattern_size(self) -> tuple[int, int]:
        """OpenCV's patternSize (corners per row, corners per column)."""
        return self.cols, self.rows

    def object_points(self) -> NDArray[np.float32]:
        """(cols * rows, 3) corner positions in the board frame (m, z = 0), in OpenCV's order."""
        grid = np.mgrid[0 : self.cols, 0 : self.rows].T.reshape(-1, 2)
        points = np.zeros((self.cols * self.rows, 3), dtype=np.float32)
        points[:, :2] = grid * self.square_m
        return points


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """intrinsics (with rms_px and views set), views_used, views_total, and the indices of the
    views in which the board was not found."""

    intrinsics: CameraIntrinsics
    views_used: int
    views_total: int
    rejected: tuple[int, ...]

    @property
    def rms_px(self) -> float:
        assert self.intrinsics.rms_px is not None
        return self.intrinsics.rms_px


def find_corners(image: np.ndarray, board: Checkerboard) -> NDArray[np.float32] | None:
    """(cols * rows, 2) sub-pixel corner positions (px) of `board` in a BGR or grey image, or
    None when the whole board is not visible."""
    cv2 = load_cv2()
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(grey, board.pattern_size, flags=flags)
    if not found:
        return None
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 1e-3)
    corners = cv2.cornerSubPix(grey, corners, (5, 5), (-1, -1), criteria)
    return np.array(corners.reshape(-1, 2), dtype=np.float32)


def calibrate(
    images: Iterable[np.ndarray], board: Checkerboard, min_views: int = MIN_VIEWS
) -> CalibrationResult:
    """Intrinsics from views of `board` (all the same size, BGR or grey).

    Raises CameraCalibrationError when the images differ in size or fewer than `min_views` of them
    show the whole board.
    """
    cv2 = load_cv2()
    image_points: list[NDArray[np.float32]] = []
    rejected: list[int] = []
    size: tuple[int, int] | None = None
    total = 0
    for index, image in enumerate(images):
        total += 1
        this_size = (int(image.shape[1]), int(image.shape[0]))
        if size is None:
            size = this_size
        elif this_size != size:
            raise CameraCalibrationError(
                f"view {index} is {this_size[0]}x{this_size[1]} px, the first was "
                f"{size[0]}x{size[1]}: calibrate one resolution at a time"
            )
        corners = find_corners(image, board)
        if corners is None:
            rejected.append(index)
            logger.debug("view %d: board not found", index)
        else:
            image_points.append(corners)
    if size is None or len(image_points) < max(min_views, 3):
        raise CameraCalibrationError(
            f"the {board.cols}x{board.rows} board was found in {len(image_points)} of {total} "
            f"views; need at least {max(min_views, 3)} (show the whole board, tilted in "
            "different directions, across the image)"
        )
    objects = [board.object_points()] * len(image_points)
    rms, k, dist, _, _ = cv2.calibrateCamera(
        objects, [p.reshape(-1, 1, 2) for p in image_points], size, None, None
    )
    intrinsics = CameraIntrinsics(
        camera_matrix=k,
        dist_coeffs=np.asarray(dist).reshape(-1),
        image_size=size,
        rms_px=float(rms),
        views=len(image_points),
        description=f"checkerboard {board.cols}x{board.rows}, {board.square_m * 1000:g} mm",
    )
    logger.info("calibrated from %d of %d views, RMS %.3f px", len(image_points), total, rms)
    return CalibrationResult(intrinsics, len(image_points), total, tuple(rejected))


__all__ = ["MIN_VIEWS", "CalibrationResult", "Checkerboard", "calibrate", "find_corners"]
