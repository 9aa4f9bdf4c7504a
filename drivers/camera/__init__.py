"""Camera drivers: the abstract base, a live OpenCV capture, a video-file replay and a demo (the
shipped hand photo moving on a circle)."""

from drivers.camera.camera import CameraDriver, CameraFrame
from drivers.camera.demo_camera import DemoCameraConfig
from drivers.camera.opencv_camera import CameraStats, OpenCVCamera, OpenCVCameraConfig
from drivers.camera.replay_camera import ReplayCamera, ReplayCameraConfig

__all__ = [
    "CameraDriver",
    "CameraFrame",
    "CameraStats",
    "DemoCameraConfig",
    "OpenCVCamera",
    "OpenCVCameraConfig",
    "ReplayCamera",
    "ReplayCameraConfig",
]
