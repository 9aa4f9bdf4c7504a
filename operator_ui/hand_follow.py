"""The hand-follow view: per console, a camera that keeps the live palm and the locked target in
view, looking along the approach, with the robot's arm hidden so it does not fill the view
(the hand stays drawn). Hidden rather than translucent: a hidden link costs the software renderer
nothing, where a translucent one is still drawn, and sorted, every frame.

A console follows from its "Hand follow" click until its operator takes the camera (orbits,
or picks another view): the camera it reports is then further than TAKEN_M from where it was
last put. Until the browser has first reported a camera near one put (its reports of the old
camera may still be on their way), a far camera is not taken to be the operator's.
The arm is shared by every console (one scene node per link), so it is hidden while any console
follows.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Sequence

import numpy as np
import viser
from numpy.typing import NDArray

from operator_ui.camera_presets import CameraView, hand_follow_view

MOVE_M = 0.004
"""The camera is moved once the view it should have is this far (m) from the one it has."""
RECENT_PUTS = 20
"""A report is compared with this many of the last cameras put (1 s of robot updates)."""
TAKEN_M = 0.03
"""A following console's camera this far (m) from where it was put: its operator took it."""


class HandFollow:
    """The consoles following the hand, and the arm's links to hide while any does."""

    def __init__(self, server: viser.ViserServer, arm_handles: Sequence[viser.MeshHandle]) -> None:
        self._server = server
        self._arm_handles = list(arm_handles)
        self._lock = threading.Lock()
        self._following: dict[int, CameraView] = {}  # client id -> the view it was last put in
        self._acknowledged: set[int] = set()  # clients that have reported a camera near it
        self._listening: set[int] = set()
        self._recent: dict[int, deque[NDArray[np.float64]]] = {}  # the last positions put
        self._palm: NDArray[np.float64] | None = None
        self._target: NDArray[np.float64] | None = None
        self._hidden = False
        self.moves = 0
        """How many times a following camera was moved."""

    @property
    def following(self) -> tuple[int, ...]:
        with self._lock:
            return tuple(self._following)

    def start(self, client: viser.ClientHandle) -> CameraView | None:
        """`client` follows the hand from now on (None: no live palm pose yet)."""
        with self._lock:
            if self._palm is None:
                return None
            view = hand_follow_view(self._palm, self._target)
            self._following[client.client_id] = view
            self._acknowledged.discard(client.client_id)
            self._recent[client.client_id] = deque([np.array(view.position)], maxlen=RECENT_PUTS)
            listen = client.client_id not in self._listening
            self._listening.add(client.client_id)
        if listen:  # the camera the browser reports (client.camera also holds what was put)
            client.camera.on_update(lambda camera, cid=client.client_id: self._report(cid, camera))
        _put(client, view)
        self._hide_arm()
        return view

    def _report(self, client_id: int, camera: viser.CameraHandle) -> None:
        """The browser reported its camera: once near one put, later cameras far from every
        recent one are the operator's (a server preset or an orbit)."""
        with self._lock:
            if client_id in self._following and self._off(client_id, camera.position) <= TAKEN_M:
                self._acknowledged.add(client_id)

    def _off(self, client_id: int, position) -> float:
        """Distance (m) of a camera position from the nearest of the recent ones put."""
        return min(_distance(position, p) for p in self._recent[client_id])

    def stop(self, client_id: int) -> None:
        with self._lock:
            self._following.pop(client_id, None)
            self._acknowledged.discard(client_id)
            self._listening.discard(client_id)
        self._hide_arm()

    def update(
        self, vis_T_palm: NDArray[np.float64], target_vis_T_palm: NDArray[np.float64] | None
    ) -> None:
        """The live palm (4x4, vis) and the locked target's palm pose (None: no lock) of this
        robot update: move the following cameras that should move, drop those taken."""
        clients = self._server.get_clients()
        moves: list[tuple[viser.ClientHandle, CameraView]] = []
        with self._lock:
            self._palm = np.array(vis_T_palm, dtype=np.float64)
            self._target = None if target_vis_T_palm is None else np.array(target_vis_T_palm)
            if not self._following:
                return
            view = hand_follow_view(self._palm, self._target)
            for client_id, last in list(self._following.items()):
                client = clients.get(client_id)
                if client is None or (
                    client_id in self._acknowledged
                    and self._off(client_id, client.camera.position) > TAKEN_M
                ):
                    del self._following[client_id]  # gone, or its operator took the camera
                    self._acknowledged.discard(client_id)
                    continue
                if (
                    _distance(view.position, last.position) > MOVE_M
                    or _distance(view.look_at, last.look_at) > MOVE_M
                ):
                    self._following[client_id] = view
                    self._recent[client_id].append(np.array(view.position))
                    moves.append((client, view))
        for client, moved in moves:
            _put(client, moved)
            self.moves += 1
        self._hide_arm()

    def _hide_arm(self) -> None:
        with self._lock:
            hide = bool(self._following)
            if hide == self._hidden:
                return
            self._hidden = hide
        with self._server.atomic():
            for handle in self._arm_handles:
                handle.visible = not hide

    @property
    def arm_hidden(self) -> bool:
        return self._hidden


def _distance(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a, dtype=np.float64) - np.asarray(b, np.float64)))


def _put(client: viser.ClientHandle, view: CameraView) -> None:
    with client.atomic():
        client.camera.position = view.position
        client.camera.look_at = view.look_at
        client.camera.up_direction = (0.0, 0.0, 1.0)
