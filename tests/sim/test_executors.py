"""The choice of executor: the default path needs no Ray, the console's settings choose it."""

from __future__ import annotations

import subprocess
import sys

from server.core.settings import Settings
from sim.executors import ExecutorConfig


def test_the_process_pool_path_never_imports_ray() -> None:
    code = (
        "import sys\n"
        "sys.modules['ray'] = None  # as if not installed: importing it would raise\n"
        "import server.cli.generate, server.jobs.catalogue, server.jobs.runner\n"
        "from sim.executors import ExecutorConfig, executor_session, make_executor\n"
        "with executor_session(ExecutorConfig(), 2):\n"
        "    make_executor(ExecutorConfig(), 1).submit(print, 'inline').result()\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout == "inline\n"


def test_the_console_settings_choose_the_executor(monkeypatch) -> None:
    monkeypatch.delenv("ATCONSOLE_GENERATION_EXECUTOR", raising=False)
    monkeypatch.delenv("ATCONSOLE_RAY_ADDRESS", raising=False)
    assert Settings().generation_executor_config == ExecutorConfig("process", None)
    monkeypatch.setenv("ATCONSOLE_GENERATION_EXECUTOR", "ray")
    monkeypatch.setenv("ATCONSOLE_RAY_ADDRESS", "ray://head:10001")
    assert Settings().generation_executor_config == ExecutorConfig("ray", "ray://head:10001")
