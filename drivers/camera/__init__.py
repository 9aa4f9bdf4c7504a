"""Camera drivers: the abstract base, a live OpenCV capture and a video-file replay."""

from drivers.camera.camera import CameraDriver, CameraFrame
from drivers.camera.opencv_camera import CameraStats, OpenCVCamera, OpenCVCameraConfig
from drivers.camera.replay_camera import ReplayCamera, ReplayCameraConfig

__all__ = [
    "CameraDriver",
    "CameraFrame",
    "CameraStats",
    "OpenCVCamera",
    "OpenCVCameraConfig",
    "ReplayCamera",
    "ReplayCameraConfig",
]
