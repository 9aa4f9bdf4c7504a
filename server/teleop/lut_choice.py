"""Which finger lookup tables teleoperation and finger calibration start from."""

from __future__ import annotations

from pathlib import Path

from mapping.default_lut import DEFAULT_LUT_PATH
from server.core.settings import Settings


def lookup_path(settings: Settings) -> Path:
    """The lookup tables teleoperation uses: ATCONSOLE_FINGER_LUT if set, else the newest
    calibration saved from the console, else the shipped default."""
    if settings.finger_lut:
        return Path(settings.finger_lut)
    saved = sorted((settings.data_dir / "luts").glob("fingers-*.json"))
    return saved[-1] if saved else DEFAULT_LUT_PATH
