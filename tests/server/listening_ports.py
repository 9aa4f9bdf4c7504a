"""The TCP ports a process listens on, from /proc (its socket fds' inodes in /proc/net/tcp*)."""

from __future__ import annotations

import os
from pathlib import Path

_LISTEN = "0A"


def listening_ports(pid: int) -> set[int]:
    """Every TCP port (IPv4 and IPv6) process `pid` holds a listening socket on."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:  # closed meanwhile
            continue
        if target.startswith("socket:["):
            inodes.add(target[len("socket:[") : -1])
    ports = set()
    for table in ("tcp", "tcp6"):
        path = Path(f"/proc/{pid}/net/{table}")
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state == _LISTEN and inode in inodes:
                ports.add(int(local.rsplit(":", 1)[1], 16))
    return ports
