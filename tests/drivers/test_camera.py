"""Camera drivers against small video files written with cv2.VideoWriter."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pytest

from drivers.camera import (
    CameraFrame,
    OpenCVCamera,
    OpenCVCameraConfig,
    ReplayCamera,
    ReplayCameraConfig,
)
from drivers.errors import DriverConfigError, DriverError
from drivers.registry import build_driver

cv2 = pytest.importorskip("cv2", reason="camera tests need opencv-python-headless")

W, H, N_FRAMES, FPS = 64, 48, 20, 50.0


def write_video(path: Path, n: int = N_FRAMES, fps: float = FPS) -> Path:
    """Frame i is a flat grey of level 10 * i with a white square, MJPG in an AVI."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (W, H))
    assert writer.isOpened()
    for i in range(n):
        image = np.full((H, W, 3), 10 * i, np.uint8)
        image[4:12, 4:12] = 255
        writer.write(image)
    writer.release()
    return path


def level(frame: CameraFrame) -> int:
    """The frame number encoded in the image (MJPG is lossy: round the grey level)."""
    return round(float(np.median(frame.image[20:, 20:])) / 10)


def wait_until(predicate, timeout: float = 1.5) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached in time")
        time.sleep(0.005)


@pytest.fixture
def video(tmp_path) -> Path:
    return write_video(tmp_path / "clip.avi")


def test_camera_frame_validation():
    frame = CameraFrame(np.zeros((H, W, 3), np.uint8), frame_index=0, stamp=1.0)
    assert frame.size == (W, H) and frame.age(now=1.25) == pytest.approx(0.25)
    with pytest.raises(ValueError, match="read-only"):
        frame.image[0, 0, 0] = 1
    with pytest.raises(ValueError, match=r"\(H, W, 3\) uint8"):
        CameraFrame(np.zeros((H, W), np.uint8), 0, 0.0)
    with pytest.raises(ValueError, match="uint8"):
        CameraFrame(np.zeros((H, W, 3), np.float32), 0, 0.0)


def test_replay_plays_at_native_fps(video):
    with ReplayCamera(ReplayCameraConfig(path=str(video), loop=False)) as cam:
        assert cam.fps == pytest.approx(FPS)
        first = cam.wait_for_frame(timeout=0.5)
        assert first.image.shape == (H, W, 3) and first.image.dtype == np.uint8
        t0 = time.monotonic()
        time.sleep(0.2)  # 10 frame periods at 50 fps
        frame = cam.latest_frame()
        elapsed = time.monotonic() - t0
        assert abs(frame.frame_index - first.frame_index - elapsed * FPS) <= 3
        assert level(frame) == frame.frame_index  # the image is the frame it claims to be
        assert frame.stamp <= time.monotonic() and frame.age() < 0.1
        wait_until(lambda: cam.finished)
        assert cam.latest_frame().frame_index == N_FRAMES - 1 and level(cam.latest_frame()) == 19


def test_replay_stamps_frames_when_due_and_times_their_decoding(video):
    """As a camera: frame i is captured (stamped) at t0 + i / fps and decoded after, so its
    decoding is part of its latency (`grab_s`), not hidden before the stamp."""
    seen: dict[int, CameraFrame] = {}
    with ReplayCamera(ReplayCameraConfig(path=str(video), loop=False)) as cam:
        last = None
        while last != N_FRAMES - 1:
            frame = cam.wait_for_frame(0.5, last)
            last = frame.frame_index
            seen[frame.frame_index] = frame
            published = time.monotonic()
            assert frame.stamp + frame.grab_s <= published
    indices = sorted(seen)
    assert len(indices) >= N_FRAMES // 2
    t0 = seen[indices[0]].stamp - indices[0] / FPS
    for i in indices:
        assert seen[i].stamp == pytest.approx(t0 + i / FPS, abs=1e-6)  # on the timeline
    decoded = [seen[i].grab_s for i in indices[1:]]  # the first is decoded on connect()
    assert (
        all(g > 0.0 for g in decoded) and max(decoded) < 0.25
    )  # a 64x48 frame (a loaded CI: slack)


def test_replay_loops(video):
    with ReplayCamera(ReplayCameraConfig(path=str(video), loop=True, speed=10.0)) as cam:
        wait_until(lambda: (f := cam.latest_frame()) is not None and f.frame_index > 2 * N_FRAMES)
        frame = cam.latest_frame()
        assert cam.loops >= 2 and not cam.finished
        assert level(frame) == frame.frame_index % N_FRAMES  # skipped frames are counted too


def test_replay_open_errors(tmp_path):
    with pytest.raises(DriverError, match="does not exist"):
        ReplayCamera(ReplayCameraConfig(path=str(tmp_path / "none.avi"))).connect()
    text = tmp_path / "notes.avi"
    text.write_text("not a video")
    cam = ReplayCamera(ReplayCameraConfig(path=str(text)))
    with pytest.raises(DriverError, match="cannot decode"):
        cam.connect()
    assert not cam.is_connected


def test_opencv_camera_captures_and_counts_drops(video):
    cam = OpenCVCamera(OpenCVCameraConfig(source=str(video), reconnect=False))
    with cam:
        wait_until(lambda: cam.stats.read_failures == 1)  # end of the file
        stats = cam.stats
        assert stats.captured == N_FRAMES
        assert stats.overwritten == N_FRAMES - 1  # nobody read them before the next came
        frame = cam.latest_frame()
        assert frame.frame_index == N_FRAMES - 1 and level(frame) == N_FRAMES - 1
        # Stamped when grab() had the frame, decoded (retrieve) after: that is its grab_s.
        assert 0.0 < frame.grab_s < 0.25 and frame.stamp + frame.grab_s <= time.monotonic()
        assert cam.wait_for_frame(timeout=0.05) is frame
        with pytest.raises(DriverError, match="no camera frame within"):
            cam.wait_for_frame(timeout=0.02, newer_than=frame.frame_index)
    assert not cam.is_connected
    cam.disconnect()  # twice is fine


def test_opencv_camera_reconnects_with_backoff(tmp_path):
    path = write_video(tmp_path / "live.avi", n=5)
    cfg = OpenCVCameraConfig(source=str(path), backoff_initial_s=0.02, backoff_max_s=0.08)
    with OpenCVCamera(cfg) as cam:
        wait_until(lambda: cam.stats.reconnects >= 1 and cam.stats.captured >= 10)
        assert cam.latest_frame().frame_index >= 9  # counting goes on across reopenings
        path.unlink()  # the source disappears: reopen attempts fail, backing off
        wait_until(lambda: cam.stats.failed_reopens >= 2)
        failed = cam.stats.failed_reopens
        time.sleep(0.2)
        assert cam.stats.failed_reopens - failed <= 4  # 0.2 s at >= 0.08 s apart (capped)
        write_video(path, n=5)  # plugged back in
        before = cam.stats.captured
        wait_until(lambda: cam.stats.captured > before)


def test_opencv_camera_open_failure_is_clear(tmp_path):
    with pytest.raises(DriverError, match="cannot open camera source 99"):
        OpenCVCamera(OpenCVCameraConfig(source=99)).connect()
    missing = str(tmp_path / "missing.avi")
    with pytest.raises(DriverError, match="device index, video file path or stream URL"):
        OpenCVCamera(OpenCVCameraConfig(source=missing)).connect()


def test_registry_and_config_validation(video):
    assert isinstance(build_driver("camera", {"type": "opencv", "source": 0}), OpenCVCamera)
    cam = build_driver("camera", {"type": "replay", "path": str(video), "loop": False})
    assert isinstance(cam, ReplayCamera)
    for config, match in (
        ({"type": "opencv", "lens": "wide"}, "unknown opencv camera keys"),
        ({"type": "opencv", "source": 1.5}, "int or a str"),
        ({"type": "opencv", "backoff_initial_s": 3.0}, "backoff"),
        ({"type": "replay"}, "needs 'path'"),
        ({"type": "replay", "path": "x", "speed": -1}, "speed"),
    ):
        with pytest.raises(DriverConfigError, match=match):
            build_driver("camera", config)


def test_missing_opencv_is_a_clear_driver_error(monkeypatch, video):
    monkeypatch.setitem(sys.modules, "cv2", None)  # as if opencv were not installed
    with pytest.raises(DriverError, match="pip install opencv-python-headless"):
        ReplayCamera(ReplayCameraConfig(path=str(video))).connect()


def test_demo_camera_replays_the_hand_photo_on_a_circle() -> None:
    from drivers import build_driver
    from drivers.camera.demo_camera import DemoCameraConfig, demo_video

    config = DemoCameraConfig(period_s=1.0, fps=10.0)
    assert demo_video(config) == demo_video(config)  # rendered once, then reused
    camera = build_driver("camera", {"type": "demo", "period_s": 1.0, "fps": 10.0})
    with camera:
        first = camera.wait_for_frame(3.0)
        later = camera.wait_for_frame(3.0, newer_than=first.frame_index)
    assert first.size == (640, 480) and later.frame_index > first.frame_index


@pytest.mark.parametrize(
    ("config", "message"),
    [({"fps": 0}, "fps in"), ({"radius_px": float("nan")}, "finite"), ({"size": 2}, "unknown")],
)
def test_demo_camera_rejects_bad_settings(config, message) -> None:
    from drivers import build_driver

    with pytest.raises(DriverConfigError, match=message):
        build_driver("camera", {"type": "demo", **config})
