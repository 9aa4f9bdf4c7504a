"""Checkerboard calibration on views rendered with a known camera, and the CLI around it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mapping import camera_intrinsics
from mapping.camera_calibration import Checkerboard, calibrate, find_corners
from mapping.errors import CameraCalibrationError
from server.cli.main import main as cli_main

cv2 = pytest.importorskip("cv2")

W, H = 640, 480
K = np.array([[620.0, 0.0, 325.0], [0.0, 615.0, 236.0], [0.0, 0.0, 1.0]])
BOARD = Checkerboard(cols=8, rows=5, square_m=0.03)
PX = 40  # texture pixels per square
MARGIN = PX  # white border around the squares, px


def _board_texture() -> np.ndarray:
    """(cols + 1) x (rows + 1) squares, black at the corner, inside a white margin."""
    squares = (np.indices((BOARD.rows + 1, BOARD.cols + 1)).sum(axis=0) % 2) * 255
    image = np.kron(squares, np.ones((PX, PX))).astype(np.uint8)
    return np.pad(image, MARGIN, constant_values=255)


def _view(texture: np.ndarray, camera_T_board: np.ndarray) -> np.ndarray:
    """The board seen through K: texture px -> board plane (m) -> image (homography)."""
    s = BOARD.square_m / PX
    offset = (MARGIN + PX) * s  # inner corner (0, 0) lies one square inside the margin
    texture_to_board = np.array([[s, 0, -offset], [0, s, -offset], [0, 0, 1]])
    plane = np.column_stack([camera_T_board[:3, 0], camera_T_board[:3, 1], camera_T_board[:3, 3]])
    # Texture pixel centres sit at integer coordinates; the board's corners at pixel edges.
    half = np.array([[1, 0, 0.5], [0, 1, 0.5], [0, 0, 1]])
    homography = K @ plane @ texture_to_board @ half
    grey = cv2.warpPerspective(texture, homography, (W, H), flags=cv2.INTER_LINEAR, borderValue=200)
    return cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)


def _poses(n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    centre = np.array([BOARD.cols - 1, BOARD.rows - 1, 0]) * BOARD.square_m / 2
    poses = []
    for _ in range(n):
        rotation = Rotation.from_rotvec(rng.uniform(-0.5, 0.5, 3) * [1, 1, 0.4])
        board_T_centre = np.eye(4)
        board_T_centre[:3, 3] = -centre
        pose = np.eye(4)
        pose[:3, :3] = rotation.as_matrix()
        pose[:3, 3] = [rng.uniform(-0.04, 0.04), rng.uniform(-0.03, 0.03), rng.uniform(0.4, 0.6)]
        poses.append(pose @ board_T_centre)
    return poses


@pytest.fixture(scope="module")
def views() -> list[np.ndarray]:
    texture = _board_texture()
    return [_view(texture, pose) for pose in _poses(8)]


def test_corners_match_the_projection(views) -> None:
    pose = _poses(1)[0]
    corners = find_corners(views[0], BOARD)
    assert corners is not None and corners.shape == (40, 2)
    rvec, _ = cv2.Rodrigues(pose[:3, :3])
    expected, _ = cv2.projectPoints(BOARD.object_points(), rvec, pose[:3, 3], K, None)
    errors = np.linalg.norm(corners - expected.reshape(-1, 2), axis=1)
    assert np.median(errors) < 0.5  # px


def test_calibration_recovers_the_camera_within_2_percent(views) -> None:
    blank = np.full((H, W, 3), 200, np.uint8)
    result = calibrate([*views, blank], BOARD)
    k = result.intrinsics
    assert result.views_used == 8 and result.views_total == 9 and result.rejected == (8,)
    assert k.views == 8 and k.image_size == (W, H) and result.rms_px < 0.5
    for got, want in ((k.fx, 620), (k.fy, 615), (k.cx, 325), (k.cy, 236)):
        assert abs(got - want) / want < 0.02, (got, want)


def test_too_few_views_are_refused(views) -> None:
    blank = np.full((H, W, 3), 200, np.uint8)
    with pytest.raises(CameraCalibrationError, match="found in 2 of 4 views; need at least 5"):
        calibrate([views[0], views[1], blank, blank], BOARD)
    with pytest.raises(CameraCalibrationError, match="calibrate one resolution"):
        calibrate([views[0], views[0][:240]], BOARD)


def test_board_spec() -> None:
    board = Checkerboard.parse("9x6", 25.0)
    assert board.pattern_size == (9, 6) and board.square_m == pytest.approx(0.025)
    assert board.object_points()[1].tolist() == pytest.approx([0.025, 0.0, 0.0])
    with pytest.raises(CameraCalibrationError, match="COLSxROWS"):
        Checkerboard.parse("9 by 6", 25.0)
    with pytest.raises(CameraCalibrationError, match="at least 3x3"):
        Checkerboard.parse("2x6", 25.0)
    with pytest.raises(CameraCalibrationError, match="square size"):
        Checkerboard.parse("9x6", 0.0)


def test_cli_writes_the_intrinsics_file(views, tmp_path: Path, caplog) -> None:
    for i, view in enumerate(views):
        cv2.imwrite(str(tmp_path / f"view_{i:02d}.png"), view)
    out = tmp_path / "camera.json"
    argv = [
        "calibrate",
        "camera",
        "--images",
        str(tmp_path / "view_*.png"),
        "--board",
        "8x5",
        "--square",
        "30",
        "--out",
        str(out),
    ]
    assert cli_main(argv) == 0
    loaded = camera_intrinsics.load(out)
    assert loaded.views == 8 and abs(loaded.fx - 620) < 12
    argv_few = [*argv[:3], str(tmp_path / "view_0[01].png"), *argv[4:]]
    assert cli_main(argv_few) == 1
    assert "need at least 5" in caplog.text
    assert cli_main([*argv[:3], str(tmp_path / "none_*.png"), *argv[4:]]) == 1
    assert "no files match" in caplog.text
