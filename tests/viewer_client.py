"""A minimal viser viewer for tests without a browser: it opens the websocket, says where its
camera is (viser counts a client as connected from its first camera message) and reads nothing
(the server's messages pile up unread). Closing it disconnects the client."""

from __future__ import annotations

import threading
from collections.abc import Callable

import msgspec
import viser
from viser import _messages
from websockets.sync.client import ClientConnection, connect

from tests.teleop.waiting import wait_until


def _camera_message() -> bytes:
    message = _messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0),
        position=(0.0, -1.0, 1.0),
        fov=1.0,
        near=0.01,
        far=100.0,
        image_height=480,
        image_width=640,
        look_at=(0.0, 0.0, 0.0),
        up_direction=(0.0, 0.0, 1.0),
    )
    return msgspec.msgpack.encode(message.as_serializable_dict())


def wait_for(condition: Callable[[], bool], timeout_s: float = 20.0, what: str = "") -> None:
    """Fail unless `condition()` becomes true within `timeout_s` s."""
    if not wait_until(condition, timeout_s, period=0.02):
        raise AssertionError(f"timed out after {timeout_s} s waiting for {what or condition}")


class Viewer:
    """One connected viser client of `server` (a context manager; `client_id` once connected).
    `headers`: sent with the handshake (a console's viser port wants its gate's secret,
    `console.viewer_gate.headers()`)."""

    def __init__(self, server: viser.ViserServer, headers: dict[str, str] | None = None) -> None:
        self._server = server
        before = set(server.get_clients())
        self._ws: ClientConnection = connect(
            f"ws://127.0.0.1:{server.get_port()}",
            subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
            max_size=None,
            additional_headers=headers,
        )
        self._ws.send(_camera_message())
        self._stop = threading.Event()
        self._reader = threading.Thread(target=self._drain, daemon=True)
        self._reader.start()
        wait_for(lambda: set(server.get_clients()) - before, what="the client to connect")
        self.client_id: int = max(set(server.get_clients()) - before)

    def _drain(self) -> None:
        """Read (and drop) what the server sends, so that its buffers never fill."""
        while not self._stop.is_set():
            try:
                self._ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            except Exception:
                return

    @property
    def client(self) -> viser.ClientHandle:
        return self._server.get_clients()[self.client_id]

    def click(self, button: viser.GuiButtonHandle) -> None:
        """Click `button` as this browser does (a GUI update message over its websocket)."""
        message = _messages.GuiUpdateMessage(button._impl.uuid, {"value": True})
        self._ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def close(self) -> None:
        self._stop.set()
        self._ws.close()
        self._reader.join(timeout=5)
        wait_for(
            lambda: self.client_id not in self._server.get_clients(),
            what="the client to disconnect",
        )

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
