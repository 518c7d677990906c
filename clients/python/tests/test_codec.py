"""The binary frame layout of api/stream.md, decoded without a server."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from telar_client import FrameFormatError, decode_frame, encode_frame


def handmade(step: int, time: float, positions: list[float] | None, strain: list[float] | None, n: int) -> bytes:
    """A frame built byte by byte from the table in stream.md, independent of encode_frame."""
    fields = (1 if positions is not None else 0) | (2 if strain is not None else 0)
    out = b"TLRF" + struct.pack("<H", 1) + struct.pack("<H", fields)
    out += struct.pack("<Q", step) + struct.pack("<d", time) + struct.pack("<I", n)
    for v in positions or []:
        out += struct.pack("<f", v)
    for v in strain or []:
        out += struct.pack("<f", v)
    return out


def test_decodes_both_arrays_at_their_offsets() -> None:
    pos = [0.0, 1.0, 2.0, 3.5, -4.25, 5.0]
    strain = [0.125, 7.5]
    data = handmade(2**40 + 3, 0.482, pos, strain, 2)
    assert len(data) == 28 + 12 * 2 + 4 * 2
    frame = decode_frame(data, particles=2)
    assert frame.step == 2**40 + 3
    assert frame.time == 0.482
    assert frame.particles == 2
    assert frame.positions is not None and frame.strain_energy is not None
    assert frame.positions.dtype == np.float32 and frame.positions.shape == (2, 3)
    assert frame.positions.tolist() == [[0.0, 1.0, 2.0], [3.5, -4.25, 5.0]]
    assert frame.strain_energy.dtype == np.float32 and frame.strain_energy.tolist() == strain
    assert frame.observables is None


def test_positions_only_and_strain_only() -> None:
    only_pos = decode_frame(handmade(5, 0.5, [1, 2, 3], None, 1))
    assert only_pos.positions is not None and only_pos.positions.tolist() == [[1, 2, 3]]
    assert only_pos.strain_energy is None
    only_strain = decode_frame(handmade(6, 0.6, None, [9.0, 8.0, 7.0], 3))
    assert only_strain.positions is None
    assert only_strain.strain_energy is not None and only_strain.strain_energy.tolist() == [9.0, 8.0, 7.0]
    header_only = decode_frame(handmade(7, 0.7, None, None, 4))
    assert header_only.particles == 4 and header_only.positions is None and header_only.strain_energy is None


def test_encode_matches_the_layout() -> None:
    pos = np.arange(12, dtype=np.float32).reshape(4, 3)
    strain = np.array([1, 2, 3, 4], dtype=np.float32)
    assert encode_frame(9, 1.5, 4, pos, strain) == handmade(9, 1.5, pos.ravel().tolist(), strain.tolist(), 4)
    back = decode_frame(encode_frame(9, 1.5, 4, pos, strain), particles=4)
    assert back.positions is not None and np.array_equal(back.positions, pos)


def test_decoded_arrays_are_writable_copies() -> None:
    frame = decode_frame(handmade(1, 0.1, [1, 2, 3], [4], 1))
    assert frame.positions is not None
    frame.positions[0, 0] = 42.0  # would raise on a read-only view of the message
    assert frame.positions[0, 0] == 42.0


GOOD = handmade(10, 1.0, [0.0] * 6, [0.0] * 2, 2)


@pytest.mark.parametrize(
    ("data", "particles", "words"),
    [
        (GOOD[:27], None, "shorter than the 28-byte header"),
        (b"", None, "shorter"),
        (b"TLRG" + GOOD[4:], None, "magic"),
        (GOOD[:4] + struct.pack("<H", 2) + GOOD[6:], None, "version 2"),
        (GOOD[:4] + struct.pack(">H", 1) + GOOD[6:], None, "version 256"),  # big-endian header
        (GOOD[:6] + struct.pack("<H", 3 | 4) + GOOD[8:], None, "unknown field bits"),
        (GOOD + b"\0", None, "expected 60"),
        (GOOD[:-1], None, "expected 60"),
        (GOOD[:6] + struct.pack("<H", 1) + GOOD[8:], None, "expected 52"),  # says positions only, carries both
        (GOOD, 3, "the session has 3"),
    ],
    ids=[
        "short-header",
        "empty",
        "magic",
        "version-2",
        "big-endian-header",
        "reserved-bits",
        "one-byte-more",
        "one-byte-less",
        "fields-disagree-with-length",
        "particle-count",
    ],
)
def test_malformed_frames_are_refused(data: bytes, particles: int | None, words: str) -> None:
    with pytest.raises(FrameFormatError, match=words):
        decode_frame(data, particles=particles)
