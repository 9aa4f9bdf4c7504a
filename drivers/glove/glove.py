"""Abstract glove driver and the per-finger human joint angles it delivers."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from drivers.device import FrameSource

FINGER_NAMES: tuple[str, ...] = ("thumb", "index", "middle", "ring", "pinky")


@dataclass(frozen=True, eq=False)
class GloveFrame:
    """One glove sample: human finger joint angles theta_h, read-only numpy arrays.

    theta_h: (5, 3) float64, rad. Row f is finger FINGER_NAMES[f]; columns are the flexion of
        joints 1, 2, 3 of that finger (thumb: Thumb1 CMC, Thumb2 MCP, Thumb3 IP; other
        fingers: MCP, PIP, DIP). Positive = curling toward the palm; 0 = the T-pose (flat hand).
    abduction: (5,) float64, rad. Spread of joint 1 of each finger in the palm plane (rotation
        about the palm normal); abduction[0] is the thumb's, the input of the hand's thumb yaw.
    thumb_rotation: rad. Rotation of Thumb1 about the hand's long axis (opposition), the input
        of the hand's thumb roll.
    frame_index: the source's frame counter.
    stamp: time.monotonic() (s) when the frame was received (or, for replays, due).
    """

    theta_h: np.ndarray
    abduction: np.ndarray
    thumb_rotation: float
    frame_index: int
    stamp: float

    def __post_init__(self) -> None:
        theta = np.array(self.theta_h, dtype=np.float64)
        abduction = np.array(self.abduction, dtype=np.float64)
        if theta.shape != (5, 3) or abduction.shape != (5,):
            raise ValueError(
                f"GloveFrame needs theta_h of shape (5, 3) and abduction (5,), "
                f"got {theta.shape} and {abduction.shape}"
            )
        if not (np.isfinite(theta).all() and np.isfinite(abduction).all()) or not np.isfinite(
            self.thumb_rotation
        ):
            raise ValueError("GloveFrame angles must be finite")
        theta.setflags(write=False)
        abduction.setflags(write=False)
        object.__setattr__(self, "theta_h", theta)
        object.__setattr__(self, "abduction", abduction)
        object.__setattr__(self, "thumb_rotation", float(self.thumb_rotation))

    @property
    def thumb_abduction(self) -> float:
        """Thumb spread in the palm plane, rad (abduction[0])."""
        return float(self.abduction[0])

    def finger(self, name: str) -> np.ndarray:
        """theta_h row (3,) of finger `name`, rad."""
        return np.asarray(self.theta_h[FINGER_NAMES.index(name)], dtype=np.float64)

    def age(self, now: float | None = None) -> float:
        """Seconds since `stamp` (monotonic clock)."""
        return (time.monotonic() if now is None else now) - self.stamp


class GloveDriver(FrameSource[GloveFrame]):
    """A source of GloveFrames that keeps only the latest one."""

    kind = "glove"
