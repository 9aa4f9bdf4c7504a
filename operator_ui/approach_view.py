"""The locked target's approach in the scene: the pre-grasp pose and the straight path in."""

from __future__ import annotations

import numpy as np
import viser
from numpy.typing import NDArray

from operator_ui.guidance import pregrasp_pose
from sim.transforms import wxyz_position_from_se3

PATH_RGB = (20, 20, 20)
AXES_LENGTH_M = 0.04


class ApproachView:
    """Nodes under `root`: `path` (pre-grasp -> grasp palm origin) and `pregrasp` (axes); no
    label beside the locked ghost's own (the gauges name the pre-grasp and its distance).
    `show` replaces them, `clear` removes them."""

    def __init__(self, server: viser.ViserServer, root: str = "/target/approach") -> None:
        self._server = server
        self._root = root
        self._handles: list[viser.SceneNodeHandle] = []

    @property
    def shown(self) -> bool:
        return bool(self._handles)

    def show(self, target_vis_T_palm: NDArray[np.float64], standoff_m: float) -> None:
        """Draw the approach onto a grasp palm pose (4x4, vis) from `standoff_m` m back."""
        pregrasp = pregrasp_pose(target_vis_T_palm, standoff_m)
        wxyz, position = wxyz_position_from_se3(pregrasp)
        segment = np.array([[pregrasp[:3, 3], target_vis_T_palm[:3, 3]]], dtype=np.float32)
        scene = self._server.scene
        with self._server.atomic():
            self.clear()
            self._handles = [
                scene.add_line_segments(
                    f"{self._root}/path",
                    segment,
                    colors=PATH_RGB,
                    thickness=3.0,
                    thickness_units="screen",
                ),
                scene.add_frame(
                    f"{self._root}/pregrasp",
                    wxyz=wxyz,
                    position=position,
                    axes_length=AXES_LENGTH_M,
                    axes_radius=AXES_LENGTH_M / 20,
                ),
            ]

    def clear(self) -> None:
        for handle in self._handles:
            handle.remove()
        self._handles = []
