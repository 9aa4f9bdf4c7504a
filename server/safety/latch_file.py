"""The motion latch on disk: one pre-sized file, overwritten in place and fsynced.

The file is made FILE_BYTES long once (`posix_fallocate`: its blocks are reserved), so storing a
state later rewrites blocks the file already owns and a full disk cannot refuse it. A state is
its JSON padded with spaces to FILE_BYTES (JSON ignores trailing whitespace), written with one
`pwrite` at offset 0 and `fsync`. A write torn by a crash leaves a file that does not parse,
which starts latched (fail safe). Temporary files older schemes left beside it
(`.motion_latch.json.*`) are removed when the file is opened. Every unreadable file (missing
permissions, a directory, bad UTF-8, bad or too deeply nested JSON, wrong types) loads as a
latched fault naming the reason.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

logger = logging.getLogger(__name__)

FILE_BYTES = 256 * 1024
"""The file's fixed size; a state's JSON larger than this keeps its newest faults only."""


class LatchFile:
    """Loads and stores `LatchState`s (given as dicts) at `path`."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._remove_stale_temporaries()

    def _remove_stale_temporaries(self) -> None:
        for stale in self.path.parent.glob(f".{self.path.name}.*"):
            try:
                stale.unlink()
                logger.info("removed stale motion latch temporary %s", stale)
            except OSError as e:
                logger.warning("stale motion latch temporary %s not removed: %s", stale, e)

    def load_dict(self) -> dict[str, Any] | None:
        """The stored dict; None if there is no file. ValueError (the reason) if unreadable."""
        try:
            raw = self.path.read_bytes()
        except FileNotFoundError:
            return None
        except OSError as e:  # a directory, no permission, an I/O error
            raise ValueError(f"cannot be read: {e}") from e
        try:
            data = json.loads(raw.decode("utf-8"))
        except UnicodeDecodeError as e:
            raise ValueError(f"not UTF-8: {e}") from e
        except RecursionError as e:
            raise ValueError("JSON nested too deeply") from e
        except json.JSONDecodeError as e:
            raise ValueError(f"not JSON: {e}") from e
        if not isinstance(data, dict):
            raise ValueError(f"not a JSON object but {type(data).__name__}")
        return data

    def save_dict(self, data: dict[str, Any], shrink: Callable[[dict[str, Any]], dict[str, Any]]):
        """Overwrite the file in place with `data` (`shrink(data)` drops old entries while it
        does not fit); OSError if it cannot be stored."""
        text = json.dumps(data, indent=1).encode()
        while len(text) > FILE_BYTES:
            smaller = shrink(data)
            if smaller == data:
                raise OSError(f"motion latch state of {len(text)} bytes does not fit")
            data, text = smaller, json.dumps(smaller, indent=1).encode()
        padded = text + b" " * (FILE_BYTES - len(text))
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            if os.fstat(fd).st_size < FILE_BYTES:
                os.posix_fallocate(fd, 0, FILE_BYTES)  # once: the blocks are the file's
                _fsync_folder(self.path.parent)
            written = os.pwrite(fd, padded, 0)
            if written != len(padded):
                raise OSError(f"short write to {self.path}: {written} of {len(padded)} bytes")
            os.fsync(fd)
        finally:
            os.close(fd)


def _fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
