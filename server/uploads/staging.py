"""Staging an uploaded mesh: streamed to a file in the data dir, size-capped, format sniffed."""

from __future__ import annotations

import re
import uuid
from dataclasses import dataclass
from pathlib import Path

from fastapi import UploadFile

from server.errors import ServerError
from server.uploads.mesh_sniff import ACCEPTED_FORMATS, sniff_mesh_format

SNIFF_BYTES = 4096
CHUNK_BYTES = 1 << 20
DISPLAY_NAME_CHARS = 64


class UploadRefusedError(ServerError):
    """The uploaded file cannot be accepted; `status` is the HTTP status that says why."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass(frozen=True)
class StagedMesh:
    """An upload written to `path` (suffix = the sniffed format), `size` bytes; `display_name`
    is the user's file name, as messages name it."""

    path: Path
    fmt: str
    size: int
    display_name: str


def display_name(filename: str | None) -> str:
    """A client's file name fit for messages: its last path part, printable characters only,
    at most DISPLAY_NAME_CHARS ("the mesh file" when nothing is left)."""
    base = re.split(r"[/\\]", filename or "")[-1]
    name = "".join(c for c in base if c.isprintable()).strip()
    if len(name) > DISPLAY_NAME_CHARS:
        name = name[: DISPLAY_NAME_CHARS - 3] + "..."
    return name or "the mesh file"


async def stage_upload(upload: UploadFile, folder: Path, max_bytes: int) -> StagedMesh:
    """Copy the upload to a fresh file in `folder` chunk by chunk; refuse an empty file (422),
    one over `max_bytes` (413) or one whose bytes are no mesh format (415), naming it by the
    client's file name. The file is removed on refusal; on success the caller owns it."""
    folder.mkdir(parents=True, exist_ok=True)
    name = display_name(upload.filename)
    path = folder / f"{uuid.uuid4().hex}.part"
    size, head = 0, b""
    try:
        with path.open("wb") as out:
            while chunk := await upload.read(CHUNK_BYTES):
                size += len(chunk)
                if size > max_bytes:
                    raise UploadRefusedError(
                        413, f"{name} is over {max_bytes} bytes; at most that is accepted"
                    )
                if len(head) < SNIFF_BYTES:
                    head += chunk[: SNIFF_BYTES - len(head)]
                out.write(chunk)
        if size == 0:
            raise UploadRefusedError(422, f"{name} is empty")
        fmt = sniff_mesh_format(head, size)
        if fmt is None:
            raise UploadRefusedError(
                415,
                f"unrecognised mesh format in {name} (the file name is not trusted); "
                f"accepted: {ACCEPTED_FORMATS}",
            )
    except BaseException:
        path.unlink(missing_ok=True)
        raise
    return StagedMesh(path.rename(path.with_suffix(f".{fmt}")), fmt, size, name)


__all__ = ["StagedMesh", "UploadRefusedError", "stage_upload"]
