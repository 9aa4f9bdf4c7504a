"""Hand landmarks and the wrist tracker on a real photo and on a synthetic video made from it.

One HandLandmarkDetector serves the whole module (loading the model takes about 0.5 s).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from assets import asset_path
from drivers.camera import CameraFrame
from drivers.camera.synthetic_video import ImageMotion, write_video
from mapping.camera_intrinsics import estimate_intrinsics
from mapping.errors import IntrinsicsError
from mapping.hand_landmarks import HandLandmarkDetector, HandLandmarkerConfig
from mapping.wrist_tracker import WristObservation, WristTracker, WristTrackerConfig

cv2 = pytest.importorskip("cv2")
pytest.importorskip("mediapipe", reason="hand tracking needs mediapipe (scripts/install)")

PHOTO = asset_path("camera", "hand_photo.jpg")
W, H, FPS = 640, 480, 30.0
SETTLE = 8


@pytest.fixture(scope="module")
def detector() -> Iterator[HandLandmarkDetector]:
    with HandLandmarkDetector(HandLandmarkerConfig()) as shared:
        yield shared


@pytest.fixture(scope="module")
def photo() -> np.ndarray:
    image = cv2.imread(str(PHOTO))
    assert image is not None and image.shape == (H, W, 3)
    return image


class Clock:
    """Frame stamps that keep increasing across the tests sharing the detector."""

    t = 1000.0
    index = 0

    @classmethod
    def frame(cls, image: np.ndarray) -> CameraFrame:
        cls.t += 1.0 / FPS
        cls.index += 1
        return CameraFrame(image=image, frame_index=cls.index, stamp=cls.t)


def test_photo_gives_21_plausible_landmarks(detector: HandLandmarkDetector, photo) -> None:
    hands = [detector.detect(Clock.frame(photo)) for _ in range(3)]
    hand = hands[-1]
    assert hand is not None
    assert hand.image.shape == (21, 2) and hand.world.shape == (21, 3)
    assert hand.image.dtype == np.float64 and np.all(np.isfinite(hand.world))
    # The fingertips lie inside the photo (the wrist is cut off at its left edge).
    tips = hand.image_px[[4, 8, 12, 16, 20]]
    assert np.all((tips >= 0) & (tips <= [W, H]))
    # Fingers point to the right in the photo: every tip is right of its MCP joint.
    for mcp, tip in ((5, 8), (9, 12), (13, 16), (17, 20)):
        assert hand.image_px[tip, 0] > hand.image_px[mcp, 0] + 50
    # Metric hand size: wrist to middle MCP 6..12 cm, index to pinky MCP 4..10 cm.
    assert 0.06 < np.linalg.norm(hand.world[9] - hand.world[0]) < 0.12
    assert 0.04 < np.linalg.norm(hand.world[5] - hand.world[17]) < 0.10
    assert hand.handedness == "Left" and hand.score > 0.8  # an open left palm


def test_mirrored_photo_is_labelled_the_other_hand(photo) -> None:
    flipped = np.ascontiguousarray(photo[:, ::-1])
    for mirror, expected in ((False, "Right"), (True, "Left")):
        with HandLandmarkDetector(HandLandmarkerConfig(mirror=mirror)) as fresh:
            hands = [fresh.detect(CameraFrame(flipped, i, i / FPS)) for i in range(3)]
        assert hands[-1] is not None and hands[-1].handedness == expected


def test_blank_frame_is_rejected_with_a_counted_reason(detector: HandLandmarkDetector) -> None:
    tracker = WristTracker(estimate_intrinsics(W, H), detector=detector)
    blank = np.full((H, W, 3), 128, np.uint8)
    assert tracker.process(Clock.frame(blank)) is None
    assert tracker.process(Clock.frame(blank)) is None
    assert tracker.rejections["no_hand"] == 2


def test_wrong_hand_and_frame_size_are_rejected(detector: HandLandmarkDetector, photo) -> None:
    only_right = WristTrackerConfig(landmarks=HandLandmarkerConfig(hand="Right"))
    with HandLandmarkDetector(only_right.landmarks) as right:
        tracker = WristTracker(estimate_intrinsics(W, H), only_right, detector=right)
        for _ in range(2):
            assert tracker.process(Clock.frame(photo)) is None
    assert tracker.rejections["wrong_hand"] == 2
    small = WristTracker(estimate_intrinsics(320, 240), detector=detector)
    with pytest.raises(IntrinsicsError, match="640x480"):
        small.process(Clock.frame(photo))


def test_observation_fields_and_repeated_frames(detector: HandLandmarkDetector, photo) -> None:
    tracker = WristTracker(estimate_intrinsics(W, H), detector=detector)
    frame = Clock.frame(photo)
    observation = tracker.process(frame)
    assert isinstance(observation, WristObservation)
    assert observation.stamp == frame.stamp and observation.frame_index == frame.frame_index
    assert observation.camera_T_wrist.shape == (4, 4)
    assert observation.handedness == "Left" and 0 < observation.confidence <= 1
    assert 0 <= observation.reprojection_error_px < 15
    assert set(observation.timings) == {"grab", "colour", "landmarks", "pnp", "filter"}
    assert 0.1 < observation.camera_T_wrist[2, 3] < 1.0  # in front of the camera, m
    assert tracker.process(frame) is None and tracker.rejections["repeated_frame"] == 1


def test_a_gap_restarts_the_filter(detector: HandLandmarkDetector, photo) -> None:
    tracker = WristTracker(
        estimate_intrinsics(W, H), WristTrackerConfig(reset_gap_s=0.2), detector=detector
    )
    tracker.process(Clock.frame(photo))
    tracker.process(Clock.frame(photo))
    assert tracker.filter_resets == 0
    Clock.t += 0.5
    observation = tracker.process(Clock.frame(photo))
    assert observation is not None and tracker.filter_resets == 1
    np.testing.assert_allclose(
        observation.camera_T_wrist, observation.raw_camera_T_wrist, atol=1e-12
    )


# Synthetic video: the photo shrunk by 0.6 onto a 640x480 canvas and moved by a similarity
# (rotation about the image centre, scale, translation), one (angle deg CCW as displayed, scale,
# dx px, dy px) per frame, changing slowly enough for the landmarker to track. It starts with
# SETTLE still frames: the landmarker, coming from the previous test's full-size hand, converges
# within them, and the last 3 give the reference pose.
def _motion() -> list[tuple[float, float, float, float]]:
    still = [(0.0, 1.0, 0.0, 0.0)] * SETTLE
    rotate = [(a, 1.0, 0.0, 0.0) for a in np.linspace(0, 25, 8)[1:]] + [(25.0, 1.0, 0, 0)]
    back = [(a, 1.0, 0.0, 0.0) for a in np.linspace(25, 0, 6)[1:]]
    shift = [(0.0, 1.0, dx, 0.6 * dx) for dx in np.linspace(0, 80, 6)[1:]] + [(0, 1, 80, 48)]
    home = [(0.0, 1.0, 80 - 80 * t, 48 - 48 * t) for t in np.linspace(0, 1, 5)[1:]]
    scale = [(0.0, s, 0.0, 0.0) for s in np.linspace(1, 1.3, 6)[1:]] + [(0, 1.3, 0, 0)]
    return still + rotate + back + shift + home + scale


def test_synthetic_video_motion_is_recovered(
    detector: HandLandmarkDetector, photo, tmp_path: Path
) -> None:
    motion = _motion()
    video = write_video(tmp_path / "hand.avi", photo, [ImageMotion(*m) for m in motion], FPS)
    intrinsics = estimate_intrinsics(W, H, 60.0)
    tracker = WristTracker(intrinsics, detector=detector)
    capture = cv2.VideoCapture(str(video))
    observations = []
    while True:
        ok, image = capture.read()
        if not ok:
            break
        observations.append(tracker.process(Clock.frame(image)))
    capture.release()
    assert len(observations) == len(motion)
    assert sum(o is None for o in observations) == 0, tracker.rejections

    reference = observations[SETTLE - 3 : SETTLE]
    base = np.mean([o.raw_camera_T_wrist[:3, 3] for o in reference], axis=0)
    base_rotation = Rotation.from_matrix([o.raw_camera_T_wrist[:3, :3] for o in reference]).mean()
    f = intrinsics.fx
    for (angle, scale, dx, dy), obs in zip(motion[SETTLE:], observations[SETTLE:], strict=True):
        pose = obs.raw_camera_T_wrist
        # In-plane rotation: about the optical axis, CCW on screen = negative about camera +z.
        # Tolerance 4 deg about z; the tilt PnP reads into off-centre views stays below 15 deg.
        rotation = Rotation.from_matrix(pose[:3, :3]) * base_rotation.inv()
        rotvec = np.degrees(rotation.as_rotvec())
        assert abs(rotvec[2] - (-angle)) < 4.0, (angle, rotvec)
        assert np.linalg.norm(rotvec[:2]) < 15.0, (angle, rotvec)
        if angle == 0.0 and scale == 1.0 and (dx, dy) != (0.0, 0.0):
            # Image translation d px: the wrist's bearing (x / z, y / z) * f moves by d; the
            # error vector (direction and magnitude together) stays within 15% of d plus 4 px.
            moved = f * (pose[:2, 3] / pose[2, 3] - base[:2] / base[2])
            error = np.linalg.norm(moved - (dx, dy))
            assert error < 0.15 * np.hypot(dx, dy) + 4.0, (dx, dy, moved)
        # Depth: an image scaled by s means the hand is s times closer (within 10%).
        assert abs(pose[2, 3] / base[2] * scale - 1) < 0.10, (scale, pose[2, 3], base[2])
    # The filtered pose follows: at the end of the still 1.3x segment it is within 2 cm.
    final = observations[-1]
    assert np.linalg.norm(final.camera_T_wrist[:3, 3] - final.raw_camera_T_wrist[:3, 3]) < 0.02


def test_lite_model_finds_the_same_landmarks_within_a_few_pixels(
    detector: HandLandmarkDetector, photo
) -> None:
    full = [detector.detect(Clock.frame(photo)) for _ in range(3)][-1]
    with HandLandmarkDetector(HandLandmarkerConfig(model="lite")) as lite_detector:
        lite = [lite_detector.detect(Clock.frame(photo)) for _ in range(3)][-1]
    assert full is not None and lite is not None
    error = np.linalg.norm(lite.image_px - full.image_px, axis=1) / full.extent_px
    # Measured: mean 4.6 px, max 12.7 px (a thumb joint) on this photo.
    assert error.mean() < 0.03 and error.max() < 0.08, (error, full.extent_px)
