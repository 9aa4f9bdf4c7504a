"""Pure codec of the Axis Studio / Axis Neuron BVH broadcast: binary (64-byte header) and string."""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from drivers.errors import DriverError
from drivers.glove.axis_skeleton import broadcast_value_count

# Binary datagram, little-endian, header packed to 64 bytes (NeuronDataReader `BvhDataHeader`):
#
#     offset size  field
#     0      2     u16 token 0xDDFF (bytes FF DD)
#     2      4     u8[4] data version: build, revision, minor, major (1.1.0.0 = 00 00 01 01)
#     6      2     u16 DataCount, number of float32 values that follow
#     8      1     u8 WithDisp (1: every joint has a position)
#     9      1     u8 WithReference (1: a reference joint of 6 values comes first)
#     10     4     u32 AvatarIndex
#     14     32    char[32] AvatarName, NUL padded
#     46     4     u32 FrameIndex
#     50     12    3 x u32 reserved
#     62     2     u16 token 0xEEFF (bytes FF EE)
#     64     4*N   float32[DataCount]
#
# String datagram: `<avatarIndex> <avatarName> v0 v1 ... v(N-1) ||` (ASCII, space separated,
# several avatars may follow each other, each closed by `||`). It carries no flags nor frame
# index: WithDisp/WithReference are inferred from the value count of the 59-joint skeleton.

HEADER = struct.Struct("<H4BHBBI32sI3IH")
HEADER_SIZE = HEADER.size  # 64
TOKEN_START = 0xDDFF
TOKEN_END = 0xEEFF
MAX_VALUES = 2048  # far above the 360 of a full skeleton with displacement and reference

_COUNT_FLAGS = {broadcast_value_count(d, r): (d, r) for d in (False, True) for r in (False, True)}


class GlovePacketError(DriverError, ValueError):
    """A broadcast datagram is malformed; `reason` is one of REASONS."""

    REASONS = ("truncated", "oversized", "non_finite", "bad_magic", "malformed", "layout")

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True, eq=False)
class BvhPacket:
    """One avatar frame of the broadcast. `values` is a read-only (DataCount,) float32 array."""

    avatar_index: int
    avatar_name: str
    frame_index: int
    values: np.ndarray
    with_disp: bool
    with_ref: bool
    version: tuple[int, int, int, int] = (1, 1, 0, 0)  # major, minor, revision, build

    def __post_init__(self) -> None:
        values = np.array(self.values, dtype="<f4").reshape(-1)
        values.setflags(write=False)
        object.__setattr__(self, "values", values)


def encode_binary(packet: BvhPacket) -> bytes:
    """Binary datagram of `packet`."""
    name = packet.avatar_name.encode("utf-8")
    if len(name) > 31:
        raise ValueError(f"avatar name is {len(name)} bytes, at most 31 fit the header")
    if len(packet.values) > MAX_VALUES:
        raise ValueError(f"{len(packet.values)} values exceed the {MAX_VALUES} accepted")
    major, minor, revision, build = packet.version
    header = HEADER.pack(
        TOKEN_START,
        build,
        revision,
        minor,
        major,
        len(packet.values),
        int(packet.with_disp),
        int(packet.with_ref),
        packet.avatar_index,
        name,
        packet.frame_index,
        0,
        0,
        0,
        TOKEN_END,
    )
    return header + packet.values.tobytes()


def decode_binary(data: bytes) -> BvhPacket:
    """Parse a binary datagram; GlovePacketError (with its reason) if it is malformed."""
    if len(data) < HEADER_SIZE:
        raise GlovePacketError("truncated", f"binary packet of {len(data)} bytes < 64-byte header")
    fields = HEADER.unpack_from(data)
    if fields[0] != TOKEN_START or fields[-1] != TOKEN_END:
        raise GlovePacketError(
            "bad_magic",
            f"header tokens {fields[0]:#06x}/{fields[-1]:#06x}, expected 0xddff/0xeeff",
        )
    count = fields[5]
    if count > MAX_VALUES:
        raise GlovePacketError("oversized", f"DataCount {count} > {MAX_VALUES} accepted")
    expected = HEADER_SIZE + 4 * count
    if len(data) < expected:
        raise GlovePacketError(
            "truncated", f"binary packet of {len(data)} bytes, header announces {expected}"
        )
    if len(data) > expected:
        raise GlovePacketError(
            "oversized", f"binary packet of {len(data)} bytes, header announces {expected}"
        )
    values = np.frombuffer(data, dtype="<f4", count=count, offset=HEADER_SIZE)
    if not np.isfinite(values).all():
        raise GlovePacketError("non_finite", "binary packet carries NaN or infinite values")
    build, revision, minor, major = fields[1:5]
    return BvhPacket(
        avatar_index=fields[8],
        avatar_name=fields[9].split(b"\0", 1)[0].decode("utf-8", "replace"),
        frame_index=fields[10],
        values=values,
        with_disp=bool(fields[6]),
        with_ref=bool(fields[7]),
        version=(major, minor, revision, build),
    )


def encode_string(packet: BvhPacket) -> bytes:
    """String datagram of `packet` (values with 9 significant digits: exact for float32)."""
    if not packet.avatar_name or any(c.isspace() for c in packet.avatar_name):
        raise ValueError(f"avatar name {packet.avatar_name!r} must be non-empty without spaces")
    body = " ".join(f"{v:.9g}" for v in packet.values.tolist())
    return f"{packet.avatar_index} {packet.avatar_name} {body} ||".encode("ascii")


def decode_string(data: bytes, frame_index: int = 0) -> list[BvhPacket]:
    """Parse a string datagram (one packet per `||`-closed avatar); frame_index is assigned."""
    try:
        text = data.decode("ascii").strip("\0\r\n\t ")
    except UnicodeDecodeError as e:
        raise GlovePacketError("malformed", f"string packet is not ASCII: {e}") from e
    if not text.endswith("||"):
        raise GlovePacketError("truncated", "string packet does not end with '||'")
    packets = [_decode_avatar(chunk, frame_index) for chunk in text.split("||") if chunk.strip()]
    if not packets:
        raise GlovePacketError("malformed", "string packet holds no avatar")
    return packets


def _decode_avatar(chunk: str, frame_index: int) -> BvhPacket:
    tokens = chunk.split()
    if len(tokens) < 3:
        raise GlovePacketError("truncated", f"string avatar has only {len(tokens)} tokens")
    if tokens[0].isdigit() and not _is_number(tokens[1]):
        index, name, numbers = int(tokens[0]), tokens[1], tokens[2:]
    elif not _is_number(tokens[0]):
        index, name, numbers = 0, tokens[0], tokens[1:]
    else:
        raise GlovePacketError("malformed", "string avatar does not start with index and name")
    if len(numbers) > MAX_VALUES:
        raise GlovePacketError("oversized", f"{len(numbers)} values > {MAX_VALUES} accepted")
    try:
        values = np.array(numbers, dtype=np.float64).astype("<f4")
    except ValueError as e:
        raise GlovePacketError("malformed", f"string avatar {name!r}: {e}") from e
    if not np.isfinite(values).all():
        raise GlovePacketError("non_finite", f"string avatar {name!r} carries NaN or inf")
    with_disp, with_ref = _COUNT_FLAGS.get(len(values), (False, False))
    return BvhPacket(index, name, frame_index, values, with_disp, with_ref)


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def decode(data: bytes, frame_index: int = 0) -> list[BvhPacket]:
    """Parse either format: binary if it starts with the 0xDDFF token, else string."""
    if data[:2] == b"\xff\xdd":
        return [decode_binary(data)]
    if data[:1].isdigit() or data[:1].isalpha():
        return decode_string(data, frame_index)
    raise GlovePacketError(
        "bad_magic", f"neither a binary (FF DD) nor a string packet: starts with {data[:4]!r}"
    )
