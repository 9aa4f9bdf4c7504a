"""Recognising an uploaded mesh's format from its bytes, not its file name."""

from __future__ import annotations

import struct

FORMATS = ("stl", "obj", "ply", "glb")
ACCEPTED_FORMATS = "binary or ASCII STL, OBJ, PLY, GLB"


def sniff_mesh_format(head: bytes, size: int) -> str | None:
    """'stl', 'obj', 'ply', 'glb' or None, from the first bytes of a file of `size` bytes.

    Binary STL: an 80-byte header and a triangle count n with size == 84 + 50 n. ASCII STL starts
    with 'solid' and has a 'facet'; PLY starts with 'ply'; GLB with the magic 'glTF' version 2;
    OBJ has 'v ' vertex lines.
    """
    if head[:4] == b"glTF" and len(head) >= 12 and struct.unpack_from("<I", head, 4)[0] == 2:
        return "glb"
    if head[:3] == b"ply" and head[3:4] in (b"\n", b"\r"):
        return "ply"
    if len(head) >= 84 and size == 84 + 50 * struct.unpack_from("<I", head, 80)[0]:
        return "stl"
    text = head[:4096].decode("ascii", errors="replace").lstrip().lower()
    if text.startswith("solid") and "facet" in text:
        return "stl"
    lines = [line.strip() for line in text.splitlines()]
    if any(line.startswith("v ") for line in lines) and all(
        not line or line[0] in "#vfogslmu" for line in lines[:-1]
    ):
        return "obj"
    return None
