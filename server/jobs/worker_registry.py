"""The server's worker process groups, recorded in the data directory so that the next start
can end those a killed server left behind."""

from __future__ import annotations

import json
import logging
import os
from dataclasses import asdict, dataclass
from pathlib import Path

from server.core.process_guard import kill_group, start_ticks

logger = logging.getLogger(__name__)

RUN_DIR = "run"


@dataclass(frozen=True)
class WorkerRecord:
    """One worker process group: its leader (pid and start time) and the server that owns it."""

    pid: int
    start_ticks: int | None
    server_pid: int
    server_start_ticks: int | None
    role: str


class WorkerRegistry:
    """One JSON file per live worker group in `<data_dir>/run/`, removed when the group ends."""

    def __init__(self, data_dir: Path) -> None:
        self.folder = Path(data_dir) / RUN_DIR
        self.folder.mkdir(parents=True, exist_ok=True)

    def _path(self, pid: int) -> Path:
        return self.folder / f"worker-{pid}.json"

    def add(self, pid: int, role: str) -> WorkerRecord:
        """Record the group led by `pid` (a child of this process)."""
        me = os.getpid()
        record = WorkerRecord(pid, start_ticks(pid), me, start_ticks(me), role)
        path = self._path(pid)
        path.with_suffix(".tmp").write_text(json.dumps(asdict(record)))
        path.with_suffix(".tmp").replace(path)
        return record

    def remove(self, pid: int) -> None:
        self._path(pid).unlink(missing_ok=True)

    def records(self) -> list[WorkerRecord]:
        out = []
        for path in sorted(self.folder.glob("worker-*.json")):
            try:
                out.append(WorkerRecord(**json.loads(path.read_text())))
            except (OSError, ValueError, TypeError):
                logger.warning("unreadable worker record %s removed", path.name)
                path.unlink(missing_ok=True)
        return out

    def sweep(self) -> list[int]:
        """End the groups of servers that are gone (killed before they could end them) and drop
        their records; groups of a live server (another one on this data dir) are left alone.
        Returns the pids that were sent SIGKILL."""
        killed: list[int] = []
        for record in self.records():
            if _alive(record.server_pid, record.server_start_ticks):
                if record.server_pid != os.getpid():
                    continue
            leader = start_ticks(record.pid)
            if leader is None or leader == record.start_ticks:
                # A pid is not reused while it still names a process group, so members of this
                # group without its leader are the leader's own children.
                pids = kill_group(record.pid)
                if pids:
                    logger.warning(
                        "ended %d stale %s process(es) of server %d: %s",
                        len(pids),
                        record.role,
                        record.server_pid,
                        pids,
                    )
                killed += pids
            self.remove(record.pid)
        return killed


def _alive(pid: int, ticks: int | None) -> bool:
    now = start_ticks(pid)
    return now is not None and (ticks is None or now == ticks)


__all__ = ["RUN_DIR", "WorkerRecord", "WorkerRegistry"]
