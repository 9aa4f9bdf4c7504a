"""Camera frame -> filtered 6D wrist pose: hand landmarks, palm PnP, One Euro filter.

    config = WristTrackerConfig(landmarks=HandLandmarkerConfig(hand="Right"))
    with WristTracker(camera_intrinsics.load(path), config) as tracker:
        observation = tracker.process(frame)  # WristObservation or None
        tracker.rejections  # Counter of why frames gave no observation

Frames and the meaning of the handedness label: mapping/wrist_pose.py, mapping/hand_landmarks.py
and docs/wrist_tracking.md.
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from dataclasses import dataclass, field
from types import TracebackType

from drivers.camera.camera import CameraFrame
from mapping.camera_intrinsics import CameraIntrinsics
from mapping.hand_landmarks import HandLandmarkDetector, HandLandmarkerConfig
from mapping.one_euro import OneEuroConfig, PoseOneEuroFilter
from mapping.wrist_pose import solve_wrist_pose
from sim.transforms import Matrix4

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class WristTrackerConfig:
    """landmarks: hand choice and model thresholds.
    max_reprojection_error_px: PnP fits worse than this (RMS, px) are rejected.
    position_filter, orientation_filter: One Euro settings (beta per m/s, per rad/s).
    reset_gap_s: a gap between accepted frames longer than this (s) restarts the filter, so a
        hand that reappears elsewhere is not dragged there from its old pose.
    """

    landmarks: HandLandmarkerConfig = field(default_factory=HandLandmarkerConfig)
    max_reprojection_error_px: float = 15.0
    position_filter: OneEuroConfig = field(
        default_factory=lambda: OneEuroConfig(min_cutoff_hz=1.5, beta=5.0, d_cutoff_hz=1.0)
    )
    orientation_filter: OneEuroConfig = field(
        default_factory=lambda: OneEuroConfig(min_cutoff_hz=1.5, beta=0.5, d_cutoff_hz=1.0)
    )
    reset_gap_s: float = 0.5

    def __post_init__(self) -> None:
        if not self.max_reprojection_error_px > 0:
            raise ValueError("max_reprojection_error_px must be > 0")
        if not self.reset_gap_s > 0:
            raise ValueError("reset_gap_s must be > 0")


@dataclass(frozen=True, eq=False)
class WristObservation:
    """One tracked wrist pose.

    stamp: the frame's capture time (time.monotonic(), s); frame_index: the camera's counter.
    camera_T_wrist: (4, 4) float64, filtered; raw_camera_T_wrist: the same frame's unfiltered PnP
        pose (m; frames in mapping/wrist_pose.py).
    confidence: the model's handedness score in [0, 1] (the only per-hand score MediaPipe
        reports; detection and presence are thresholded inside the model).
    handedness: "Left" or "Right" (mapping/hand_landmarks.py says what the label means).
    reprojection_error_px: RMS of the PnP fit (px).
    timings: seconds spent per stage: "grab" (the camera driver's decoding, CameraFrame.grab_s),
        "colour" (BGR -> RGB), "landmarks" (the model), "pnp", "filter".
    """

    stamp: float
    frame_index: int
    camera_T_wrist: Matrix4
    raw_camera_T_wrist: Matrix4
    confidence: float
    handedness: str
    reprojection_error_px: float
    timings: dict[str, float]


class WristTracker:
    """Tracks one wrist through a stream of CameraFrames (one thread; frames in capture order).

    `rejections` counts why frames gave no observation: "repeated_frame", "stale_frame" (stamp
    not after the previous frame's), the landmark reasons ("no_hand", "wrong_hand",
    "low_handedness_score") and the PnP ones ("non_finite", "degenerate_palm", "pnp_failed",
    "behind_camera", "reprojection_error"). `filter_resets` counts restarts after a gap.
    """

    def __init__(
        self,
        intrinsics: CameraIntrinsics,
        config: WristTrackerConfig | None = None,
        detector: HandLandmarkDetector | None = None,
    ) -> None:
        """`detector`: an open HandLandmarkDetector to use (and not close); default: a new one
        built from `config.landmarks`."""
        self.intrinsics = intrinsics
        self.config = config or WristTrackerConfig()
        self._owns_detector = detector is None
        self.detector = detector or HandLandmarkDetector(self.config.landmarks)
        self.filter = PoseOneEuroFilter(self.config.position_filter, self.config.orientation_filter)
        self.rejections: Counter[str] = Counter()
        self.filter_resets = 0
        self._last_frame: tuple[int, float] | None = None
        self._last_accepted: float | None = None
        if not intrinsics.calibrated:
            logger.warning("wrist tracking with uncalibrated intrinsics: depths are approximate")

    def close(self) -> None:
        if self._owns_detector:
            self.detector.close()

    def __enter__(self) -> WristTracker:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def reset(self) -> None:
        """Restart the filter (the next observation is unfiltered)."""
        self.filter.reset()
        self._last_accepted = None

    def _reject(self, reason: str) -> None:
        self.rejections[reason] += 1
        logger.debug("frame rejected: %s", reason)

    def process(self, frame: CameraFrame) -> WristObservation | None:
        """The wrist pose seen in `frame`, or None (the reason counted in `rejections`).

        Raises IntrinsicsError when the frame's size differs from the intrinsics'.
        """
        self.intrinsics.check_image_size(frame.size)
        if self._last_frame is not None:
            if (frame.frame_index, frame.stamp) == self._last_frame:
                self._reject("repeated_frame")
                return None
            if frame.stamp <= self._last_frame[1]:
                self._reject("stale_frame")
                return None
        self._last_frame = (frame.frame_index, frame.stamp)

        t0 = time.perf_counter()
        hand = self.detector.detect(frame)
        t1 = time.perf_counter()
        model = self.detector.last_timings
        colour_s = model.get("colour", 0.0)
        if hand is None:
            self._reject(self.detector.last_rejection or "no_hand")
            return None
        estimate = solve_wrist_pose(
            hand.world,
            hand.image_px,
            self.intrinsics.camera_matrix,
            self.intrinsics.dist_coeffs,
            self.config.max_reprojection_error_px,
        )
        t2 = time.perf_counter()
        if estimate.camera_T_wrist is None:
            self._reject(estimate.rejection or "pnp_failed")
            return None

        if (
            self._last_accepted is not None
            and frame.stamp - self._last_accepted > self.config.reset_gap_s
        ):
            self.filter.reset()
            self.filter_resets += 1
        filtered = self.filter(frame.stamp, estimate.camera_T_wrist)
        self._last_accepted = frame.stamp
        t3 = time.perf_counter()
        return WristObservation(
            stamp=frame.stamp,
            frame_index=frame.frame_index,
            camera_T_wrist=filtered,
            raw_camera_T_wrist=estimate.camera_T_wrist,
            confidence=hand.score,
            handedness=hand.handedness,
            reprojection_error_px=estimate.reprojection_error_px,
            timings={
                "grab": frame.grab_s,
                "colour": colour_s,
                "landmarks": t1 - t0 - colour_s,
                "pnp": t2 - t1,
                "filter": t3 - t2,
            },
        )


__all__ = ["WristObservation", "WristTracker", "WristTrackerConfig"]
