"""21 hand landmarks per camera frame: the MediaPipe Tasks HandLandmarker in VIDEO mode, offline.

Landmark indices are MediaPipe's: 0 wrist; thumb 1-4 (CMC, MCP, IP, tip); index 5-8, middle
9-12, ring 13-16, pinky 17-20 (MCP, PIP, DIP, tip).

Handedness: `HandLandmarks.handedness` is the label the model gives the hand *as it appears in
the image* ("Left" or "Right"), swapped when `HandLandmarkerConfig.mirror` is set. With the
bundled model (mapping/model_bundle.py) and mediapipe 1.2.3, a left palm photographed by an
ordinary, unmirrored camera is labelled "Left" (assets/camera/hand_photo.jpg), and the same photo
flipped horizontally "Right". Other mediapipe APIs and versions label differently, so check the
label on the real camera once and set `mirror` if it names the other hand (and always for a
camera that delivers mirrored, selfie-view images).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from drivers.camera.camera import CameraFrame, load_cv2
from mapping.errors import TrackingError
from mapping.model_bundle import BUNDLES, hand_landmarker_path

logger = logging.getLogger(__name__)

NUM_LANDMARKS = 21
HANDS: tuple[str, ...] = ("Left", "Right", "any")
MODEL_VARIANTS: tuple[str, ...] = tuple(BUNDLES)


@dataclass(frozen=True)
class HandLandmarkerConfig:
    """Which hand to report and how sure the model must be.

    hand: "Left", "Right" (after `mirror`) or "any". Among several matching hands the largest in
        the image (landmark bounding box) is reported: the operator's hand is the closest one.
    mirror: swap the model's Left/Right labels (see the module docstring).
    num_hands: hands the model looks for. 1 (default) when the operator's hand is the only one
        in view; 2 lets it pick the operator's hand among two, but in VIDEO mode the palm
        detector then runs on every frame looking for the second hand (about twice the cost:
        33 vs 17 ms median per 640x480 frame on 2 cores).
    min_detection_confidence, min_presence_confidence, min_tracking_confidence: MediaPipe's
        palm detection, hand presence and tracking thresholds in [0, 1]; a hand below them is
        not reported by the model at all.
    min_handedness_score: a hand whose label score is lower is rejected when `hand` names a
        side ("any" ignores the label).
    model: the installed bundle to use: "full" (default) or "lite" (the lite landmark model:
        about half the cost per frame, landmarks within about 3 px of the full model's on the
        640x480 test photo; mapping/model_bundle.py).
    model_path: another HandLandmarker bundle (overrides `model`).
    """

    hand: str = "any"
    mirror: bool = False
    num_hands: int = 1
    min_detection_confidence: float = 0.5
    min_presence_confidence: float = 0.5
    min_tracking_confidence: float = 0.5
    min_handedness_score: float = 0.6
    model: str = "full"
    model_path: str | None = None

    def __post_init__(self) -> None:
        if self.hand not in HANDS:
            raise ValueError(f"hand must be one of {HANDS}, got {self.hand!r}")
        if self.model not in MODEL_VARIANTS:
            raise ValueError(f"model must be one of {MODEL_VARIANTS}, got {self.model!r}")
        if not 1 <= self.num_hands <= 4:
            raise ValueError(f"num_hands must be in 1..4, got {self.num_hands}")
        for name in (
            "min_detection_confidence",
            "min_presence_confidence",
            "min_tracking_confidence",
            "min_handedness_score",
        ):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {value}")


@dataclass(frozen=True, eq=False)
class HandLandmarks:
    """One detected hand.

    image: (21, 2) float64, (x / width, y / height) in the image, y down; may leave [0, 1] for
        landmarks outside the image.
    world: (21, 3) float64, metres, MediaPipe's metric hand model: origin near the hand's centre,
        axes roughly parallel to the camera's (x right, y down, z away from the camera).
    handedness: "Left" or "Right" (see the module docstring); score: its probability in [0, 1].
    image_size: (width, height) of the frame in px.
    """

    image: NDArray[np.float64]
    world: NDArray[np.float64]
    handedness: str
    score: float
    image_size: tuple[int, int]

    @property
    def image_px(self) -> NDArray[np.float64]:
        """(21, 2) float64 landmark positions in pixels."""
        return self.image * np.asarray(self.image_size, dtype=np.float64)

    @property
    def extent_px(self) -> float:
        """Diagonal of the landmarks' bounding box in pixels (a measure of the hand's size)."""
        px = self.image_px
        return float(np.linalg.norm(px.max(axis=0) - px.min(axis=0)))


class HandLandmarkDetector:
    """The HandLandmarker in VIDEO running mode; close() it or use it as a context manager.

    VIDEO mode tracks the hand from frame to frame (faster than per-image detection) and needs
    strictly increasing timestamps: a frame's `stamp` in ms, bumped by 1 ms when it does not
    exceed the previous one.
    """

    def __init__(self, config: HandLandmarkerConfig | None = None) -> None:
        self.config = config or HandLandmarkerConfig()
        try:
            import mediapipe as mp
            from mediapipe.tasks.python import BaseOptions, vision
        except ImportError as e:
            raise TrackingError(
                "hand tracking needs mediapipe: run scripts/install "
                "(it installs mediapipe without opencv-contrib-python)"
            ) from e
        config = self.config
        path = Path(config.model_path) if config.model_path else hand_landmarker_path(config.model)
        options = vision.HandLandmarkerOptions(
            base_options=BaseOptions(model_asset_path=str(path)),
            running_mode=vision.RunningMode.VIDEO,
            num_hands=self.config.num_hands,
            min_hand_detection_confidence=self.config.min_detection_confidence,
            min_hand_presence_confidence=self.config.min_presence_confidence,
            min_tracking_confidence=self.config.min_tracking_confidence,
        )
        self._mp = mp
        self._landmarker: Any = vision.HandLandmarker.create_from_options(options)
        self._last_ms: int | None = None
        self.last_rejection: str | None = None
        """Why the last detect() returned None: "no_hand", "wrong_hand", "low_handedness_score"."""
        self.last_timings: dict[str, float] = {}
        """The last frame's "colour" (BGR -> RGB into MediaPipe's image) and "landmarks" (the
        model) durations, s."""
        logger.info("hand landmarker loaded from %s", path)

    def close(self) -> None:
        """Release the model (idempotent)."""
        if self._landmarker is not None:
            self._landmarker.close()
            self._landmarker = None

    def __enter__(self) -> HandLandmarkDetector:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def _timestamp_ms(self, stamp: float) -> int:
        ms = int(round(stamp * 1000.0))
        if self._last_ms is not None and ms <= self._last_ms:
            ms = self._last_ms + 1
        self._last_ms = ms
        return ms

    def detect_all(self, frame: CameraFrame) -> list[HandLandmarks]:
        """Every hand the model reports in `frame`, labels already mirrored if configured."""
        if self._landmarker is None:
            raise TrackingError("HandLandmarkDetector is closed")
        cv2 = load_cv2()
        started = time.perf_counter()
        rgb = np.ascontiguousarray(cv2.cvtColor(frame.image, cv2.COLOR_BGR2RGB))
        image = self._mp.Image(image_format=self._mp.ImageFormat.SRGB, data=rgb)
        converted = time.perf_counter()
        result = self._landmarker.detect_for_video(image, self._timestamp_ms(frame.stamp))
        self.last_timings = {
            "colour": converted - started,
            "landmarks": time.perf_counter() - converted,
        }
        hands = []
        for image_lms, world_lms, categories in zip(
            result.hand_landmarks, result.hand_world_landmarks, result.handedness, strict=True
        ):
            if len(image_lms) != NUM_LANDMARKS or len(world_lms) != NUM_LANDMARKS:
                continue
            best = max(categories, key=lambda c: c.score)
            label = best.category_name
            if self.config.mirror:
                label = {"Left": "Right", "Right": "Left"}.get(label, label)
            hands.append(
                HandLandmarks(
                    image=np.array([(p.x, p.y) for p in image_lms], dtype=np.float64),
                    world=np.array([(p.x, p.y, p.z) for p in world_lms], dtype=np.float64),
                    handedness=label,
                    score=float(best.score),
                    image_size=frame.size,
                )
            )
        return hands

    def detect(self, frame: CameraFrame) -> HandLandmarks | None:
        """The configured hand in `frame`, or None (reason in `last_rejection`)."""
        hands = self.detect_all(frame)
        self.last_rejection = None
        if not hands:
            self.last_rejection = "no_hand"
            return None
        if self.config.hand != "any":
            hands = [h for h in hands if h.handedness == self.config.hand]
            if not hands:
                self.last_rejection = "wrong_hand"
                return None
            hands = [h for h in hands if h.score >= self.config.min_handedness_score]
            if not hands:
                self.last_rejection = "low_handedness_score"
                return None
        return max(hands, key=lambda h: h.extent_px)


__all__ = [
    "HANDS",
    "NUM_LANDMARKS",
    "HandLandmarkDetector",
    "HandLandmarkerConfig",
    "HandLandmarks",
]
