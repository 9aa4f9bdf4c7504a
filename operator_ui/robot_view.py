"""The live robot in the scene: the arm's links from its URDF and the hand at tool0."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import viser
from numpy.typing import NDArray

from operator_ui.hand_geometry import HandGeometry
from operator_ui.urdf_model import UrdfModel, wxyz_positions
from sim.arm_chain import TOOL0_LINK
from sim.arm_urdf import tool0_T_palm as default_tool0_T_palm
from sim.grasp_command import joints_from_pulses
from sim.hand_spec import ACTUATORS


def neutral(rgb: tuple[int, int, int]) -> tuple[int, int, int]:
    """The grey of the same lightness as `rgb` (0-255): the robot never shows a ghost's hue."""
    grey = int(round(0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]))
    return (grey, grey, grey)


CAPTION_ABOVE_BASE_M = np.array([0.0, 0.0, 1.1])
POSE_EPSILON = 1e-6
"""A link pose whose quaternion and position (m) move less than this is not resent."""


class RobotView:
    """The live robot under `root`, in neutral greys: /robot/arm/<link> posed in the vis world,
    and /robot/hand (a frame at the palm) holding /robot/hand/<link> posed in the palm frame.

    Each update sends only the poses that changed: when only the arm moves, the arm's links and
    the hand's frame; the fingers only when the hand's pulses change. `vis_T_base` (4x4) places
    the arm base in the vis world; `tool0_T_palm` (4x4) is the hand mounting (None:
    sim.arm_urdf.tool0_T_palm).
    """

    def __init__(
        self,
        server: viser.ViserServer,
        arm: UrdfModel,
        hand: HandGeometry,
        vis_T_base: NDArray[np.float64],
        root: str = "/robot",
        tool0_T_palm: NDArray[np.float64] | None = None,
    ) -> None:
        self._server = server
        self._arm = arm
        self._hand = hand
        self._vis_T_base = np.asarray(vis_T_base, dtype=np.float64)
        self._tool0 = arm.link_index[TOOL0_LINK]
        self._tool0_T_palm = default_tool0_T_palm() if tool0_T_palm is None else tool0_T_palm
        self._arm_rows = [arm.link_index[v.link] for v in arm.visuals]
        self._last: tuple[tuple[float, ...], tuple[int, ...]] | None = None
        self.vis_T_palm = np.eye(4)
        with server.atomic():
            self.arm_handles = [self._add(f"{root}/arm/{v.link}", v) for v in arm.visuals]
            self.hand_frame = server.scene.add_frame(f"{root}/hand", show_axes=False)
            self.hand_handles = [self._add(f"{root}/hand/{v.link}", v) for v in hand.visuals]
        self._sent: dict[int, NDArray[np.float64]] = {}  # id(handle) -> last (wxyz, position)
        self._root = root
        self.caption: viser.LabelHandle | None = None

    def set_caption(self, text: str | None) -> None:
        """A label above the robot's base saying why it moves (e.g. the idle demo), or none."""
        if self.caption is not None:
            self.caption.remove()
            self.caption = None
        if text is not None:
            above = self._vis_T_base[:3, :3] @ CAPTION_ABOVE_BASE_M + self._vis_T_base[:3, 3]
            self.caption = self._server.scene.add_label(
                f"{self._root}/caption", text, position=tuple(above), anchor="bottom-center"
            )

    @property
    def handles(self) -> list[viser.MeshHandle]:
        return [*self.arm_handles, *self.hand_handles]

    def _add(self, name: str, visual) -> viser.MeshHandle:
        return self._server.scene.add_mesh_simple(
            name,
            visual.vertices,
            visual.faces,
            color=neutral(visual.rgb),
            flat_shading=True,
            cast_shadow=False,
            receive_shadow=False,
        )

    def _send(self, handles: list, poses: NDArray[np.float64]) -> int:
        """Set the handles' poses (N, 4, 4) that changed; returns how many were sent."""
        wxyzs, positions = wxyz_positions(poses)
        sent = 0
        for handle, wxyz, position in zip(handles, wxyzs, positions, strict=True):
            pose = np.concatenate([wxyz, position])
            last = self._sent.get(id(handle))
            if last is not None and np.max(np.abs(last - pose)) < POSE_EPSILON:
                continue
            handle.wxyz = wxyz
            handle.position = position
            self._sent[id(handle)] = pose
            sent += 1
        return sent

    def update(self, arm_positions: Sequence[float], hand_pulses: Sequence[int]) -> NDArray:
        """Move the robot to joint angles (7,) rad and hand pulses (7,); returns vis_T_palm 4x4.

        Unchanged inputs send nothing.
        """
        q = tuple(float(v) for v in arm_positions)
        pulses = tuple(int(v) for v in hand_pulses)
        if len(q) != len(self._arm.joint_names) or len(pulses) != len(ACTUATORS):
            raise ValueError(
                f"expected {len(self._arm.joint_names)} arm angles (rad) and "
                f"{len(ACTUATORS)} hand pulses, got {len(q)} and {len(pulses)}"
            )
        if (q, pulses) == self._last:
            return self.vis_T_palm
        fingers_moved = self._last is None or pulses != self._last[1]
        self._last = (q, pulses)
        base_T_links = self._arm.forward(np.array(q))
        vis_T_arm = self._vis_T_base @ base_T_links[self._arm_rows]
        self.vis_T_palm = self._vis_T_base @ base_T_links[self._tool0] @ self._tool0_T_palm
        with self._server.atomic():
            self._send(self.arm_handles, vis_T_arm)
            self._send([self.hand_frame], self.vis_T_palm[None])
            if fingers_moved:
                joints = self._hand.joint_vector(joints_from_pulses(pulses))
                self._send(self.hand_handles, self._hand.palm_T_links(joints))
        return self.vis_T_palm.copy()
