"""The stream client against a scripted WebSocket server: validation of what it is sent."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Awaitable, Callable
from typing import Any

import pytest
from websockets.asyncio.server import ServerConnection, serve

from telar_client import FrameFormatError, ProtocolError, Stream, encode_frame

HELLO: dict[str, Any] = {
    "type": "hello",
    "protocol": 1,
    "session": "s1",
    "mode": "realtime",
    "grid": {"nx": 2, "ny": 1},
    "particles": 2,
    "extent": 0.1,
    "triangles": [],
    "pinned": [0],
    "broken_springs": 0,
    "status": "running",
    "step": 0,
    "spec": {},
    "frame": {"magic": "TLRF", "version": 1, "header_bytes": 28},
}
POSITIONS = [[0.0, 0.0, 0.0], [0.1, -0.01, 0.0]]


def observables(step: int) -> str:
    return json.dumps({"type": "observables", "step": step, "time": step * 1e-4, "kinetic": 0.5, "state_hash": "00ff"})


async def with_server(
    script: Callable[[ServerConnection], Awaitable[None]], client: Callable[[str], Awaitable[Any]]
) -> Any:
    async def handler(ws: ServerConnection) -> None:
        await script(ws)
        await ws.wait_closed()

    async with serve(handler, "127.0.0.1", 0) as server:
        port = next(iter(server.sockets)).getsockname()[1]
        return await client(f"ws://127.0.0.1:{port}/api/v1/sessions/s1/stream")


def test_pairs_binary_frames_with_their_observables() -> None:
    async def script(ws: ServerConnection) -> None:
        await ws.send(json.dumps(HELLO))
        await ws.send(encode_frame(10, 1e-3, 2, POSITIONS, [0.0, 0.25]))
        await ws.send(json.dumps({"type": "status", "status": "paused", "step": 10}))
        await ws.send(observables(10))
        await ws.send(json.dumps({"type": "something_new", "x": 1}))  # unknown types are events
        await ws.send(encode_frame(20, 2e-3, 2, POSITIONS, None))
        await ws.send(observables(20))
        await ws.close(1000, "session ended")

    async def client(url: str) -> Any:
        async with await Stream.open(url) as stream:
            frames = [f async for f in stream.frames(timeout=5)]
            events = [await stream.next_event(timeout=1), await stream.next_event(timeout=1)]
            return frames, events, stream.status, stream.close_code

    frames, events, status, code = asyncio.run(with_server(script, client))
    assert [f.step for f in frames] == [10, 20]
    assert frames[0].positions is not None and frames[0].positions.tolist()[1] == pytest.approx([0.1, -0.01, 0.0])
    assert frames[0].strain_energy is not None and frames[0].strain_energy.tolist() == [0.0, 0.25]
    assert frames[0].observables == {"step": 10, "time": 1e-3, "kinetic": 0.5, "state_hash": "00ff"}
    assert frames[0].state_hash == "00ff"
    assert frames[1].strain_energy is None and frames[1].observables is not None
    assert [e["type"] for e in events] == ["status", "something_new"]
    assert status == "paused" and code == 1000


@pytest.mark.parametrize(
    "bad",
    [
        encode_frame(5, 0.0, 3, [0.0] * 9, [0.0] * 3),  # three particles, the hello said two
        b"TLRF\x02\x00" + encode_frame(5, 0.0, 2, POSITIONS)[6:],  # version 2
        encode_frame(5, 0.0, 2, POSITIONS)[:-4],  # cut short
    ],
    ids=["wrong-particle-count", "version-2", "cut-short"],
)
def test_a_malformed_frame_is_raised_and_closes_the_stream(bad: bytes) -> None:
    async def script(ws: ServerConnection) -> None:
        await ws.send(json.dumps(HELLO))
        await ws.send(encode_frame(1, 1e-4, 2, POSITIONS))
        await ws.send(observables(1))
        await ws.send(bad)

    async def client(url: str) -> Any:
        stream = await Stream.open(url)
        first = await stream.next_frame(timeout=5)
        with pytest.raises(FrameFormatError):
            await stream.next_frame(timeout=5)
        await stream.wait_closed(timeout=5)
        assert await stream.next_frame(timeout=1) is None
        return first, stream.close_code

    first, code = asyncio.run(with_server(script, client))
    assert first is not None and first.step == 1
    assert code == 1002


@pytest.mark.parametrize(
    "hello",
    [
        {**HELLO, "protocol": 2},
        {**HELLO, "frame": {"magic": "TLRF", "version": 2, "header_bytes": 32}},
        {**HELLO, "type": "observables"},
    ],
    ids=["protocol-2", "frame-format-2", "not-a-hello"],
)
def test_an_unknown_protocol_is_refused(hello: dict[str, Any]) -> None:
    async def script(ws: ServerConnection) -> None:
        await ws.send(json.dumps(hello))

    async def client(url: str) -> None:
        with pytest.raises(ProtocolError):
            await Stream.open(url)

    asyncio.run(with_server(script, client))
