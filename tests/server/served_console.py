"""`atconsole serve` as a real uvicorn subprocess on a free port, its output in a log file."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import httpx

from tests.support.ports import free_port

ROOT = Path(__file__).resolve().parents[2]
START_TIMEOUT_S = 90.0


@dataclass
class ServedConsole:
    process: subprocess.Popen
    port: int
    data_dir: Path
    log_path: Path
    token: str = ""

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def auth(self) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.token}"} if self.token else {}

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(60)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(10)


def serve(tmp: Path, token: str = "", **settings: str) -> ServedConsole:
    """Start the console on `tmp`/data with ATCONSOLE_<KEY>=value for each setting; returns
    once /api/health answers."""
    port = free_port()
    data_dir, log_path = tmp / "data", tmp / "serve.log"
    env = {
        **os.environ,
        "PYTHONPATH": str(ROOT),
        "PYTHONUNBUFFERED": "1",
        "ATCONSOLE_DATA_DIR": str(data_dir),
        "ATCONSOLE_PORT": str(port),
        "ATCONSOLE_AUTH_TOKEN": token,
        "ATCONSOLE_DEMO_MOTION": "false",
        **{f"ATCONSOLE_{k.upper()}": v for k, v in settings.items()},
    }
    with log_path.open("wb") as log:
        process = subprocess.Popen(
            [sys.executable, "-m", "server.cli.main", "serve"],
            cwd=ROOT,
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
        )
    console = ServedConsole(process, port, data_dir, log_path, token)
    deadline = time.monotonic() + START_TIMEOUT_S
    while True:
        if process.poll() is not None:
            raise AssertionError(f"atconsole serve exited ({process.returncode}):\n{console.log()}")
        try:
            if httpx.get(f"{console.url}/api/health", headers=console.auth, timeout=2).is_success:
                return console
        except httpx.TransportError:
            pass
        if time.monotonic() > deadline:
            console.stop()
            raise AssertionError(f"atconsole serve did not answer:\n{console.log()}")
        time.sleep(0.25)
