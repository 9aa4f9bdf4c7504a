"""Concurrent uploads share one byte budget, checked before their bodies are read
(server/web/upload_admission.py): over a real socket, against a real uvicorn server."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator

import pytest
import uvicorn
from fastapi import FastAPI, Request

from server.web.body_limit import BodySizeLimit
from server.web.upload_admission import UploadAdmission
from tests.support.ports import free_port

BUDGET, REQUEST_MAX = 3000, 2000


@pytest.fixture(scope="module")
def server() -> Iterator[tuple[int, list[int]]]:
    app = FastAPI()
    bodies_read: list[int] = []

    @app.post("/upload")
    async def upload(request: Request) -> dict[str, int]:
        body = await request.body()
        bodies_read.append(len(body))
        return {"bytes": len(body)}

    @app.post("/other")
    async def other(request: Request) -> dict[str, int]:
        return {"bytes": len(await request.body())}

    admitted = UploadAdmission(app, ["/upload"], BUDGET, REQUEST_MAX)
    port = free_port()
    config = uvicorn.Config(
        BodySizeLimit(admitted, REQUEST_MAX), host="127.0.0.1", port=port, log_level="warning"
    )
    running = uvicorn.Server(config)
    thread = threading.Thread(target=running.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not running.started:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    yield port, bodies_read
    running.should_exit = True
    thread.join(timeout=10)


def _open(port: int, path: str, length: int | None, first: bytes) -> socket.socket:
    """A POST whose headers and first body bytes are sent; the rest is up to the caller."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=10)
    size = "Transfer-Encoding: chunked\r\n" if length is None else f"Content-Length: {length}\r\n"
    sock.sendall(f"POST {path} HTTP/1.1\r\nHost: x\r\n{size}Connection: close\r\n\r\n".encode())
    sock.sendall(first)
    return sock


def _answer(sock: socket.socket) -> str:
    chunks = []
    while chunk := sock.recv(65536):
        chunks.append(chunk)
    sock.close()
    return b"".join(chunks).decode("latin-1")


def test_an_upload_past_the_shared_budget_is_refused_before_its_body_is_read(server) -> None:
    port, bodies_read = server
    held = [_open(port, "/upload", 1400, b"x" * 100) for _ in range(2)]  # 2800 of 3000
    time.sleep(0.3)  # both admitted, their bodies still arriving
    read_before = len(bodies_read)
    refused = _open(port, "/upload", 1400, b"")  # nothing of its body sent
    answer = _answer(refused)
    assert answer.startswith("HTTP/1.1 503") and "retry-after: 2" in answer.lower()
    assert "2 uploads (0.0 MiB) are being received" in answer and "retry shortly" in answer
    assert len(bodies_read) == read_before
    # A route that takes no mesh is not held up by the uploads.
    assert _answer(_open(port, "/other", 5, b"hello")).startswith("HTTP/1.1 200")
    for sock in held:
        sock.sendall(b"x" * 1300)
        assert _answer(sock).startswith("HTTP/1.1 200")
    assert bodies_read[-2:] == [1400, 1400]
    # The budget is free again once their answers are sent.
    assert _answer(_open(port, "/upload", 1400, b"x" * 1400)).startswith("HTTP/1.1 200")


def test_an_upload_without_a_length_counts_as_the_largest_one(server) -> None:
    port, _ = server
    chunked = _open(port, "/upload", None, b"64\r\n" + b"x" * 100 + b"\r\n")  # counts 2000
    time.sleep(0.3)
    answer = _answer(_open(port, "/upload", 1500, b""))  # 2000 + 1500 > 3000
    assert answer.startswith("HTTP/1.1 503")
    small = _answer(_open(port, "/upload", 900, b"x" * 900))  # 2000 + 900 fits
    assert small.startswith("HTTP/1.1 200")
    chunked.sendall(b"0\r\n\r\n")
    assert _answer(chunked).startswith("HTTP/1.1 200")
