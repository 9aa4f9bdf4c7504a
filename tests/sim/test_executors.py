"""The default executor path needs no Ray: nothing on it imports Ray."""

from __future__ import annotations

import subprocess
import sys


def test_the_process_pool_path_never_imports_ray() -> None:
    code = (
        "import sys\n"
        "sys.modules['ray'] = None  # as if not installed: importing it would raise\n"
        "import server.generate_command, server.generation_catalogue, server.jobs\n"
        "from sim.executors import ExecutorConfig, executor_session, make_executor\n"
        "with executor_session(ExecutorConfig(), 2):\n"
        "    make_executor(ExecutorConfig(), 1).submit(print, 'inline').result()\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout == "inline\n"
