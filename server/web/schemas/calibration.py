"""Bodies of /api/calibration/fingers."""

from __future__ import annotations

from server.web.schemas.base import Body


class FingerCalibrationStatus(Body):
    """`prompt`, `done_steps` and `steps` only while a session runs (answered unset-excluded)."""

    running: bool
    last_saved: str | None
    last_issues: list[str]
    prompt: str | None = None
    done_steps: int | None = None
    steps: int | None = None


__all__ = ["FingerCalibrationStatus"]
