"""Demonstrations: episodes recorded off the control loop (recorder.py, episode_file.py), read
back and resampled (episode_data.py), managed by the console (service.py) and exported as a
LeRobotDataset v3.0 (lerobot_export.py, video.py, export_request.py).

Only the light names are re-exported here."""

from __future__ import annotations

from server.demos.errors import DemoError, EpisodeFileError
from server.demos.recorder import EpisodeRecorder, RecorderConfig, RecordingSummary

__all__ = [
    "DemoError",
    "EpisodeFileError",
    "EpisodeRecorder",
    "RecorderConfig",
    "RecordingSummary",
]
