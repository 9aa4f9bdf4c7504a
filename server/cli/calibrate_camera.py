"""`atconsole calibrate camera`: camera intrinsics from checkerboard images or a live camera."""

from __future__ import annotations

import argparse
import glob
import logging
import time

import numpy as np

logger = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--images", help="glob of board images, e.g. 'calib/*.png' (quote it)")
    source.add_argument("--camera", help="camera device index or stream URL to capture from")
    parser.add_argument(
        "--views", type=int, default=20, help="board views to capture with --camera (default 20)"
    )
    parser.add_argument(
        "--interval",
        type=float,
        default=1.0,
        help="least time between captured views, s: move the board meanwhile (default 1.0)",
    )
    parser.add_argument(
        "--timeout", type=float, default=300.0, help="give up capturing after this many s"
    )
    parser.add_argument(
        "--board", required=True, help="inner corners COLSxROWS, e.g. 9x6 for 10x7 squares"
    )
    parser.add_argument("--square", type=float, required=True, help="square side in mm")
    parser.add_argument("--min-views", type=int, default=None, help="fewest views accepted")
    parser.add_argument("--out", required=True, help="intrinsics file to write (JSON)")


def _load_images(pattern: str) -> list[np.ndarray]:
    from drivers.camera.camera import load_cv2
    from mapping.errors import CameraCalibrationError

    cv2 = load_cv2()
    paths = sorted(glob.glob(pattern))
    if not paths:
        raise CameraCalibrationError(f"no files match {pattern!r}")
    images = []
    for path in paths:
        image = cv2.imread(path)
        if image is None:
            raise CameraCalibrationError(f"{path} is not an image OpenCV reads")
        images.append(image)
    return images


def _capture_views(args: argparse.Namespace) -> list[np.ndarray]:
    from drivers.camera import OpenCVCamera, OpenCVCameraConfig
    from mapping.camera_calibration import Checkerboard, find_corners

    board = Checkerboard.parse(args.board, args.square)
    source: int | str = int(args.camera) if args.camera.isdigit() else args.camera
    views: list[np.ndarray] = []
    deadline = time.monotonic() + args.timeout
    last_view = -np.inf
    with OpenCVCamera(OpenCVCameraConfig(source=source)) as camera:
        index = None
        while len(views) < args.views and time.monotonic() < deadline:
            frame = camera.wait_for_frame(timeout=5.0, newer_than=index)
            index = frame.frame_index
            if frame.stamp - last_view < args.interval or find_corners(frame.image, board) is None:
                continue
            views.append(np.array(frame.image))
            last_view = frame.stamp
            logger.info("view %d of %d captured", len(views), args.views)
    if len(views) < args.views:
        logger.warning("timed out after %.0f s with %d views", args.timeout, len(views))
    return views


def run(args: argparse.Namespace) -> int:
    from drivers.errors import DriverError
    from mapping import camera_intrinsics
    from mapping.camera_calibration import MIN_VIEWS, Checkerboard, calibrate
    from mapping.errors import TrackingError

    try:
        board = Checkerboard.parse(args.board, args.square)
        images = _load_images(args.images) if args.images else _capture_views(args)
        min_views = MIN_VIEWS if args.min_views is None else args.min_views
        result = calibrate(images, board, min_views=min_views)
    except (TrackingError, DriverError) as e:
        logger.error("calibration failed: %s", e)
        return 1
    camera_intrinsics.dump(result.intrinsics, args.out)
    k = result.intrinsics
    logger.info(
        "wrote %s: %d of %d views used, RMS %.3f px, fx %.1f fy %.1f cx %.1f cy %.1f px",
        args.out,
        result.views_used,
        result.views_total,
        result.rms_px,
        k.fx,
        k.fy,
        k.cx,
        k.cy,
    )
    if result.rms_px > 1.0:
        logger.warning("RMS above 1 px: check the board size and that the board is flat")
    return 0
