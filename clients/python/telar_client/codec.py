"""The binary frame layout of the stream (``api/stream.md``, "Binary frames").

All numbers are little-endian. With ``n`` the particle count::

    offset  size   type      field
    0       4      ASCII     magic "TLRF"
    4       2      u16       format version (1)
    6       2      u16       fields: bit 0 positions, bit 1 strain energy
    8       8      u64       step
    16      8      f64       simulated time, s
    24      4      u32       particle count n
    28      12 n   f32 x 3n  positions (if bit 0)
    ...     4 n    f32 x n   strain energy (if bit 1)

The message is exactly ``28 + 12 n b0 + 4 n b1`` bytes long.
"""

from __future__ import annotations

import struct

import numpy as np
import numpy.typing as npt

from .errors import FrameFormatError
from .frame import Frame

__all__ = [
    "MAGIC",
    "VERSION",
    "HEADER_BYTES",
    "FIELD_POSITIONS",
    "FIELD_STRAIN_ENERGY",
    "decode_frame",
    "encode_frame",
]

MAGIC = b"TLRF"
VERSION = 1
HEADER_BYTES = 28
FIELD_POSITIONS = 1
FIELD_STRAIN_ENERGY = 2
_KNOWN_FIELDS = FIELD_POSITIONS | FIELD_STRAIN_ENERGY

# magic, version, fields, step, time, n: exactly 28 bytes, no padding.
_HEADER = struct.Struct("<4sHHQdI")
assert _HEADER.size == HEADER_BYTES

_F32LE = np.dtype("<f4")


def decode_frame(data: bytes | bytearray | memoryview, particles: int | None = None) -> Frame:
    """Decode one binary frame message.

    Args:
        data: the whole binary WebSocket message.
        particles: the session's particle count (the ``hello``'s
            ``particles``); when given, the frame's ``n`` must equal it.

    Returns:
        A :class:`Frame` with ``positions`` (``(n, 3)`` float32) and/or
        ``strain_energy`` (``(n,)`` float32) as the frame's ``fields`` say,
        and no observables.

    Raises:
        FrameFormatError: the message is shorter than the header, has another
            magic or version, sets reserved field bits, names another particle
            count, or has a length other than the layout gives.
    """
    buf = bytes(data)
    if len(buf) < HEADER_BYTES:
        raise FrameFormatError(f"binary frame of {len(buf)} bytes is shorter than the {HEADER_BYTES}-byte header")
    magic, version, fields, step, time, n = _HEADER.unpack_from(buf, 0)
    if magic != MAGIC:
        raise FrameFormatError(f"binary frame magic is {magic!r}, expected {MAGIC!r}")
    if version != VERSION:
        raise FrameFormatError(f"binary frame format version {version} is not known (this client reads {VERSION})")
    if fields & ~_KNOWN_FIELDS:
        raise FrameFormatError(f"binary frame sets unknown field bits 0x{fields & ~_KNOWN_FIELDS:04x}")
    if particles is not None and n != particles:
        raise FrameFormatError(f"binary frame has {n} particles, the session has {particles}")
    has_pos = bool(fields & FIELD_POSITIONS)
    has_strain = bool(fields & FIELD_STRAIN_ENERGY)
    expected = HEADER_BYTES + 12 * n * has_pos + 4 * n * has_strain
    if len(buf) != expected:
        raise FrameFormatError(
            f"binary frame is {len(buf)} bytes, expected {expected} "
            f"for n = {n} and fields = {fields} (positions: {has_pos}, strain energy: {has_strain})"
        )
    offset = HEADER_BYTES
    positions: npt.NDArray[np.float32] | None = None
    strain: npt.NDArray[np.float32] | None = None
    if has_pos:
        positions = np.frombuffer(buf, dtype=_F32LE, count=3 * n, offset=offset).astype(np.float32).reshape(n, 3)
        offset += 12 * n
    if has_strain:
        strain = np.frombuffer(buf, dtype=_F32LE, count=n, offset=offset).astype(np.float32)
    return Frame(step=int(step), time=float(time), particles=int(n), positions=positions, strain_energy=strain)


def encode_frame(
    step: int,
    time: float,
    particles: int,
    positions: npt.ArrayLike | None = None,
    strain_energy: npt.ArrayLike | None = None,
) -> bytes:
    """Encode a binary frame in the server's layout (for tests and tools).

    ``positions`` must have ``3 * particles`` values and ``strain_energy``
    ``particles`` values; either may be left out.
    """
    fields = 0
    parts: list[bytes] = []
    if positions is not None:
        pos = np.asarray(positions, dtype=_F32LE).reshape(-1)
        if pos.size != 3 * particles:
            raise ValueError(f"positions must hold {3 * particles} values, got {pos.size}")
        fields |= FIELD_POSITIONS
        parts.append(pos.tobytes())
    if strain_energy is not None:
        se = np.asarray(strain_energy, dtype=_F32LE).reshape(-1)
        if se.size != particles:
            raise ValueError(f"strain_energy must hold {particles} values, got {se.size}")
        fields |= FIELD_STRAIN_ENERGY
        parts.append(se.tobytes())
    header = _HEADER.pack(MAGIC, VERSION, fields, step, time, particles)
    return header + b"".join(parts)
