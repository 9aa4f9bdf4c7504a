"""How far a registration may move the appliance from where the cell file puts it.

A registration moves the workspace guard (the housing the arm must not enter), so a fit far from
the cell file's pose, a mistyped point or a wrong corner, is refused unless confirmed. The
distance is that of the appliance origins (m); the angle is the rotation between the two
orientations, theta = arccos((trace(R_file^T R_fit) - 1) / 2) (deg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from server.errors import ConsoleError

DEFAULT_MAX_SHIFT_M = 0.2
DEFAULT_MAX_TURN_DEG = 20.0


class RegistrationBoundsError(ConsoleError):
    """A fitted appliance pose is further from the cell file's than allowed (confirm to store)."""


@dataclass(frozen=True)
class RegistrationBounds:
    """`max_shift_m` (m) and `max_turn_deg` (deg) from the cell file's appliance pose."""

    max_shift_m: float = DEFAULT_MAX_SHIFT_M
    max_turn_deg: float = DEFAULT_MAX_TURN_DEG

    def offset(
        self, file_T: NDArray[np.float64], fitted_T: NDArray[np.float64]
    ) -> tuple[float, float]:
        """(distance m, angle deg) of the 4x4 pose `fitted_T` from `file_T`."""
        shift = float(np.linalg.norm(fitted_T[:3, 3] - file_T[:3, 3]))
        cos = (float(np.trace(file_T[:3, :3].T @ fitted_T[:3, :3])) - 1.0) / 2.0
        return shift, math.degrees(math.acos(min(1.0, max(-1.0, cos))))

    def check(self, file_T: NDArray[np.float64], fitted_T: NDArray[np.float64]) -> None:
        """RegistrationBoundsError (naming both offsets and the limits) if out of bounds."""
        shift, turn = self.offset(file_T, fitted_T)
        if shift > self.max_shift_m or turn > self.max_turn_deg:
            raise RegistrationBoundsError(
                f"registration refused: the fitted appliance pose is {shift:.3f} m and "
                f"{turn:.1f} deg from the cell file's (at most {self.max_shift_m:g} m and "
                f"{self.max_turn_deg:g} deg): check the points, or confirm to store it anyway"
            )
