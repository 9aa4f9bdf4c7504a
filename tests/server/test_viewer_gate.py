"""viser's own port answers only the console's relay: a real viser server behind the gate, and
every port a served console listens on probed as an outsider would."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import viser
import websockets
from websockets.sync.client import connect

from server.console.viewer_gate import RELAY_HEADER, ViewerGate
from tests.server.listening_ports import listening_ports
from tests.server.served_console import ServedConsole, serve
from tests.viewer_client import Viewer, wait_for

TOKEN = "gate-test-token-0123456789abcdef"
SUBPROTOCOL = f"viser-v{viser.__version__}"
FOREIGN = "http://evil.example"


@pytest.fixture
def gated() -> Iterator[tuple[viser.ViserServer, ViewerGate]]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    gate = ViewerGate()
    try:
        gate.close(server)
        yield server, gate
    finally:
        server.stop()


def _refused_status(url: str, **kwargs) -> int:
    """The HTTP status a websocket handshake to `url` is refused with (fails if accepted)."""
    with pytest.raises(websockets.InvalidStatus) as refused:
        with connect(url, subprotocols=[SUBPROTOCOL], open_timeout=10, **kwargs):
            pass
    return refused.value.response.status_code


def test_the_gate_refuses_handshakes_and_files_without_the_secret(gated) -> None:
    server, gate = gated
    url = f"ws://127.0.0.1:{server.get_port()}"
    assert _refused_status(url) == 403
    assert _refused_status(url, additional_headers={RELAY_HEADER: "guess"}) == 403
    assert _refused_status(url, additional_headers={RELAY_HEADER: ""}) == 403
    http_url = f"http://127.0.0.1:{server.get_port()}/"
    assert httpx.get(http_url, timeout=10).status_code == 403  # not even the client's files
    assert server.get_clients() == {}
    ok = httpx.get(http_url, headers=gate.headers(), timeout=10)
    assert ok.status_code == 200 and b"<html" in ok.content.lower()
    with Viewer(server, gate.headers()) as viewer:  # the relay's way in
        assert viewer.client_id in server.get_clients()


def test_a_client_connected_before_the_gate_closed_is_dropped() -> None:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        early = Viewer(server)
        ViewerGate().close(server)
        wait_for(lambda: early.client_id not in server.get_clients(), 10, "the early client gone")
    finally:
        server.stop()


def test_two_gates_have_different_secrets() -> None:
    one, two = ViewerGate(), ViewerGate()
    assert one.headers()[RELAY_HEADER] != two.headers()[RELAY_HEADER]
    assert len(one.headers()[RELAY_HEADER]) >= 32
    assert one.admits(one.headers()[RELAY_HEADER]) and not one.admits(two.headers()[RELAY_HEADER])


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServedConsole]:
    console = serve(Path(tmp_path_factory.mktemp("gate")), token=TOKEN)
    try:
        yield console
    finally:
        console.stop()


def test_no_port_of_the_served_console_can_be_driven_from_outside(served: ServedConsole) -> None:
    ports = listening_ports(served.process.pid)
    assert served.port in ports
    assert len(ports) >= 2, f"viser's own port should be among {ports}"  # not a vacuous scan
    for port in sorted(ports):
        base = f"127.0.0.1:{port}"
        # A foreign page without the token, and one with the operator's cookie (a page on
        # another port of this host gets it sent along), at the root and the relay's path.
        for path in ("", "/viewer"):
            status = _refused_status(f"ws://{base}{path}", origin=FOREIGN)
            assert status in (401, 403), (port, path, status)
            cookie = {"Cookie": f"atconsole_token={TOKEN}"}
            status = _refused_status(
                f"ws://{base}{path}", additional_headers=cookie, origin=FOREIGN
            )
            assert status == 403, (port, path, status)
        if port != served.port:  # viser's: even the token does not open it (only the secret)
            bearer = {"Authorization": f"Bearer {TOKEN}"}
            assert _refused_status(f"ws://{base}", additional_headers=bearer) == 403
        for method, path in (("GET", "/"), ("POST", "/api/control"), ("POST", "/api/teleop/rearm")):
            try:
                answer = httpx.request(
                    method, f"http://{base}{path}", headers={"Origin": FOREIGN}, json={},
                    timeout=10,
                )  # fmt: skip
            except httpx.TransportError:
                continue  # the port hung up: nothing acted
            assert answer.status_code in (400, 401, 403, 405), (port, method, path, answer)
    # Nobody took control or started anything through any of those ports.
    control = httpx.get(f"{served.url}/api/control", headers=served.auth, timeout=10).json()
    assert control["holder"] is None


def test_the_relay_still_reaches_viser_with_the_token_and_same_origin(
    served: ServedConsole,
) -> None:
    with connect(
        f"ws://127.0.0.1:{served.port}/viewer?token={TOKEN}",
        subprotocols=[SUBPROTOCOL],
        origin=served.url,
        open_timeout=20,
        max_size=None,
    ) as socket:
        assert socket.subprotocol == SUBPROTOCOL
        assert isinstance(socket.recv(timeout=20), bytes)  # viser's scene, relayed
