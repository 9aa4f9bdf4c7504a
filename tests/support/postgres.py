"""A throwaway PostgreSQL server for the tests: its own data dir in a temporary folder, reached
only over a private unix socket (no TCP port), run as the `postgres` user when the tests run as
root (the server refuses root), stopped and removed at the end whatever happens.

"Whatever happens" includes the test process being killed: a small reaper process (this module
run as `python -m tests.support.postgres --reap DIR`) waits on a pipe from the test process and,
once that closes, stops the server and removes its folder.
"""

from __future__ import annotations

import glob
import os
import shutil
import subprocess
import sys
import tempfile
import uuid
from pathlib import Path

SERVER_USER = "postgres"
START_TIMEOUT_S = 120  # pg_ctl -w waits at most this long for the server to accept connections
# Settings for a server whose data nobody needs after the run: no fsync, no full-page writes.
FAST_SETTINGS = (
    "fsync=off", "full_page_writes=off", "synchronous_commit=off", "listen_addresses=''",
    "max_connections=200", "shared_buffers=64MB",
)  # fmt: skip


class PostgresUnavailable(RuntimeError):
    """No PostgreSQL server binaries (or no psycopg) on this machine; the message says which."""


def find_bin_dir() -> Path:
    """The folder holding `initdb`, `pg_ctl` and `postgres`: on PATH, else the newest
    /usr/lib/postgresql/<version>/bin (where Debian's postgresql package puts them)."""
    on_path = shutil.which("pg_ctl")
    candidates = [Path(on_path).resolve().parent] if on_path else []
    versions = sorted(
        glob.glob("/usr/lib/postgresql/*/bin"),
        key=lambda p: int(Path(p).parent.name) if Path(p).parent.name.isdigit() else 0,
    )
    candidates += [Path(p) for p in reversed(versions)]
    for folder in candidates:
        if all((folder / tool).exists() for tool in ("initdb", "pg_ctl", "postgres")):
            return folder
    raise PostgresUnavailable(
        "no PostgreSQL server binaries (initdb, pg_ctl) on PATH or in /usr/lib/postgresql/*/bin; "
        "install them (Debian: apt-get install postgresql)"
    )


def _run_as_prefix() -> list[str]:
    if os.geteuid() != 0:
        return []
    runuser = shutil.which("runuser")
    if runuser is None:
        raise PostgresUnavailable("running as root and no runuser to start PostgreSQL as postgres")
    try:
        import pwd

        pwd.getpwnam(SERVER_USER)
    except KeyError as e:
        raise PostgresUnavailable(f"running as root and there is no {SERVER_USER!r} user") from e
    return [runuser, "-u", SERVER_USER, "--"]


class PostgresServer:
    """One server: `start()`, then `url(name)` / `create_database()`; `stop()` and `start()`
    again keep the data (the connection-loss tests do that); `remove()` ends it for good."""

    def __init__(self, bin_dir: Path | None = None) -> None:
        try:
            import psycopg  # noqa: F401
        except ImportError as e:
            raise PostgresUnavailable("psycopg is not installed (pip install '.[postgres]')") from e
        self.bin_dir = bin_dir or find_bin_dir()
        self._as_user = _run_as_prefix()
        self.root = Path(tempfile.mkdtemp(prefix="atconsole-pg-"))
        self.data_dir = self.root / "data"
        self.socket_dir = self.root  # the socket lives in the private folder itself
        self.log_file = self.root / "server.log"
        self._reaper: subprocess.Popen[bytes] | None = None
        self._initialised = False
        if self._as_user:
            import pwd

            entry = pwd.getpwnam(SERVER_USER)
            os.chown(self.root, entry.pw_uid, entry.pw_gid)
        self.root.chmod(0o700)
        self._start_reaper()

    # --- lifecycle ---------------------------------------------------------------------------
    def _tool(self, name: str, *args: str) -> list[str]:
        return [*self._as_user, str(self.bin_dir / name), *args]

    def _check(self, command: list[str], what: str) -> None:
        done = subprocess.run(command, capture_output=True, text=True, timeout=START_TIMEOUT_S)
        if done.returncode != 0:
            exists = self.log_file.exists()
            log = self.log_file.read_text(errors="replace")[-4000:] if exists else ""
            raise RuntimeError(
                f"PostgreSQL {what} failed ({done.returncode}): {done.stderr.strip()}\n{log}"
            )

    def start(self) -> None:
        if not self._initialised:
            self._check(
                self._tool(
                    "initdb", "-D", str(self.data_dir), "-U", "postgres", "--auth=trust",
                    "-E", "UTF8", "--locale=C", "--no-sync",
                ),
                "initdb",
            )  # fmt: skip
            self._initialised = True
        options = " ".join(f"-c {s}" for s in FAST_SETTINGS)
        options += f" -c unix_socket_directories='{self.socket_dir}'"
        self._check(
            self._tool(
                "pg_ctl", "-D", str(self.data_dir), "-l", str(self.log_file), "-w",
                "-t", str(START_TIMEOUT_S), "-o", options, "start",
            ),
            "start",
        )  # fmt: skip

    def stop(self, mode: str = "fast") -> None:
        """Stop the server (`mode` "fast": connections are ended; "immediate": as a crash)."""
        stop = self._tool("pg_ctl", "-D", str(self.data_dir), "-m", mode, "-w", "stop")
        self._check(stop, "stop")

    def running(self) -> bool:
        status = subprocess.run(
            self._tool("pg_ctl", "-D", str(self.data_dir), "status"), capture_output=True
        )
        return status.returncode == 0

    def remove(self) -> None:
        """Stop the server if it runs and delete its folder (the reaper then has nothing to do)."""
        try:
            if self._initialised and self.running():
                self.stop("immediate")
        finally:
            shutil.rmtree(self.root, ignore_errors=True)
            if self._reaper is not None:
                assert self._reaper.stdin is not None
                self._reaper.stdin.close()
                self._reaper.wait(timeout=60)
                self._reaper = None

    def _start_reaper(self) -> None:
        self._reaper = subprocess.Popen(
            [sys.executable, "-m", "tests.support.postgres", "--reap", str(self.root),
             str(self.bin_dir), *self._as_user],
            stdin=subprocess.PIPE, start_new_session=True,
            cwd=Path(__file__).resolve().parents[2],
        )  # fmt: skip

    # --- databases ---------------------------------------------------------------------------
    def url(self, database: str = "postgres") -> str:
        """The SQLAlchemy URL of `database` on this server (psycopg 3, over the socket)."""
        return f"postgresql+psycopg://postgres@/{database}?host={self.socket_dir}"

    def admin(self) -> object:
        """An autocommit psycopg connection to the `postgres` database (caller closes it)."""
        import psycopg

        return psycopg.connect(
            host=str(self.socket_dir), user="postgres", dbname="postgres", autocommit=True
        )

    def create_database(self, template: str | None = None) -> str:
        """A new, empty (or `template`'s copy) database; returns its name."""
        name = f"t_{uuid.uuid4().hex[:16]}"
        from_template = f" TEMPLATE {template}" if template else ""
        with self.admin() as connection:  # type: ignore[attr-defined]
            connection.execute(f"CREATE DATABASE {name}{from_template}")
        return name

    def drop_database(self, name: str) -> None:
        with self.admin() as connection:  # type: ignore[attr-defined]
            connection.execute(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")


def _reap(root: Path, bin_dir: Path, as_user: list[str]) -> None:
    """Block until the test process's pipe closes, then stop the server and remove `root`."""
    sys.stdin.buffer.read()
    data_dir = root / "data"
    if (data_dir / "postmaster.pid").exists():
        subprocess.run(
            [*as_user, str(bin_dir / "pg_ctl"), "-D", str(data_dir), "-m", "immediate", "-w",
             "stop"],
            capture_output=True, timeout=120,
        )  # fmt: skip
    shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    if len(sys.argv) >= 4 and sys.argv[1] == "--reap":
        _reap(Path(sys.argv[2]), Path(sys.argv[3]), sys.argv[4:])
    else:
        sys.exit("usage: python -m tests.support.postgres --reap DIR BIN_DIR [RUNUSER...]")
