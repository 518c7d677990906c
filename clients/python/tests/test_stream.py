"""The WebSocket stream: frames, subscriptions, control and events."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from helpers import wait_until

from telar_client import (
    ControlError,
    Frame,
    NotFoundError,
    Session,
    SubscribeError,
    TelarTimeoutError,
)


def check_full_frame(frame: Frame, n: int) -> None:
    assert frame.particles == n
    assert frame.positions is not None and frame.strain_energy is not None
    assert frame.positions.shape == (n, 3)
    assert frame.positions.dtype == np.float32
    assert frame.strain_energy.shape == (n,)
    assert frame.strain_energy.dtype == np.float32
    assert np.isfinite(frame.positions).all()
    assert frame.observables is not None
    assert frame.observables["step"] == frame.step and frame.observables["time"] == frame.time
    assert "type" not in frame.observables
    assert frame.state_hash is not None and len(frame.state_hash) == 16


def test_hundred_frames_blocking(make_session: Callable[..., Session]) -> None:
    session = make_session(fps=120)
    frames: list[Frame] = []
    for frame in session.iter_frames(timeout=5):
        frames.append(frame)
        if len(frames) == 100:
            break
    assert len(frames) == 100
    for frame in frames:
        check_full_frame(frame, session.particles)
    steps = [f.step for f in frames]
    assert all(b > a for a, b in zip(steps, steps[1:])), steps
    times = [f.time for f in frames]
    assert all(b > a for a, b in zip(times, times[1:]))
    assert frames[-1].time == pytest.approx(frames[-1].step * 1e-4)
    # A realtime frame at 120 fps and speed 1 is 1/120 s of simulated time: 83 or 84 steps.
    assert all(83 <= b - a for a, b in zip(steps, steps[1:]))
    # The elastic shares add up to the observable.
    last = frames[-1]
    assert last.strain_energy is not None and last.observables is not None
    assert float(last.strain_energy.sum()) == pytest.approx(last.observables["elastic"], rel=1e-4, abs=1e-6)


def test_stream_frame_matches_the_rest_frame(make_session: Callable[..., Session]) -> None:
    session = make_session(fps=120)
    wait_until(lambda: session.info()["step"] > 0)
    session.pause()
    rest = session.frame()
    with session.open_stream() as stream:
        assert stream.status == "paused"
        first = stream.next_frame(timeout=5)  # the latest frame, sent on connecting
    assert first is not None and first.step == rest.step and first.time == rest.time
    assert first.state_hash == rest.state_hash
    assert first.positions is not None and rest.positions is not None
    assert np.array_equal(first.positions, rest.positions)
    assert first.strain_energy is not None and rest.strain_energy is not None
    assert np.array_equal(first.strain_energy, rest.strain_energy)
    assert first.observables is not None and rest.observables is not None
    assert first.observables["kinetic"] == rest.observables["kinetic"]


def test_async_frames_with_a_subscription(make_session: Callable[..., Session]) -> None:
    session = make_session(fps=120)

    async def collect() -> list[Frame]:
        got: list[Frame] = []
        async for frame in session.frames(fields=["positions"], timeout=5):
            got.append(frame)
            if len(got) == 30:
                break
        return got

    frames = asyncio.run(collect())
    assert len(frames) == 30
    # The first frame may be the one sent on connecting, before the subscription took.
    for frame in frames[2:]:
        assert frame.positions is not None and frame.positions.shape == (session.particles, 3)
        assert frame.strain_energy is None
        assert frame.observables is None
    steps = [f.step for f in frames]
    assert all(b > a for a, b in zip(steps, steps[1:]))


def test_every_and_observables_only(make_session: Callable[..., Session]) -> None:
    session = make_session(fps=120)
    with session.open_stream(every=3, fields=["observables"]) as stream:
        assert stream.stream.subscription.every == 3
        assert stream.stream.subscription.fields == ("observables",)
        # Frames published before the server applied the subscription come
        # as they were (with positions); once one comes without, all do.
        later: list[Frame] = []
        for _ in range(200):
            frame = stream.next_frame(timeout=5)
            assert frame is not None
            if frame.positions is None:
                later.append(frame)
                if len(later) == 10:
                    break
            else:
                assert not later, "a frame with positions after the subscription took effect"
    assert len(later) == 10
    for frame in later:
        assert frame.positions is None and frame.strain_energy is None
        assert frame.observables is not None and "kinetic" in frame.observables
    gaps = [b.step - a.step for a, b in zip(later, later[1:])]
    # Every third frame of 83.3 steps: 250 steps apart (more only if frames were skipped).
    assert min(gaps) >= 249 and sorted(gaps)[len(gaps) // 2] <= 251, gaps


def test_control_over_the_stream(make_session: Callable[..., Session]) -> None:
    session = make_session(fps=120)
    events: list[dict[str, Any]] = []

    async def drive() -> None:
        async with session.stream(fields=["positions", "observables"], on_event=events.append) as stream:
            assert stream.particles == session.particles and (stream.nx, stream.ny) == (8, 8)
            assert stream.triangles.shape == (2 * 7 * 7, 3)
            first = await stream.next_frame(timeout=5)
            assert first is not None

            ack = await stream.pause()
            assert (ack.op, ack.status) == ("pause", "paused") and ack.id is not None
            status = await stream.next_event("status", timeout=5)
            assert status["status"] == "paused" and stream.status == "paused"
            while True:  # frames published before the pause may still be queued
                try:
                    await stream.next_frame(timeout=0.5)
                except TelarTimeoutError:
                    break
            with pytest.raises(TelarTimeoutError):
                await stream.next_frame(timeout=0.5)

            with pytest.raises(ControlError) as err:
                await stream.pin(99, 0)
            assert (err.value.code, err.value.field) == ("invalid_value", "i")
            assert err.value.id is not None

            with pytest.raises(SubscribeError) as sub:
                await stream.subscribe(every=0)
            assert (sub.value.code, sub.value.field) == ("invalid_value", "every")
            with pytest.raises(SubscribeError) as sub:
                await stream.subscribe(fields=["bogus"])
            assert (sub.value.code, sub.value.field) == ("invalid_body", "fields[0]")

            ack = await stream.pin(3, 0)
            assert ack.op == "pin"
            pinned = await stream.next_event("pinned", timeout=5)
            assert pinned["pinned"] == [0, 3, 7] and stream.pinned == [0, 3, 7]

            ack = await stream.resume()
            assert ack.status == "running"
            frame = await stream.next_frame(timeout=5)
            assert frame is not None and frame.step >= ack.step

    asyncio.run(drive())
    applied = [e["op"] for e in events if e.get("type") == "applied"]
    assert applied == ["pause", "pin", "resume"], events


def test_rest_controls_are_heard_on_the_stream(make_session: Callable[..., Session]) -> None:
    session = make_session(fps=120)
    with session.open_stream(fields=[]) as stream:
        assert stream.stream.subscription.fields == ()
        session.pin(2, 1)
        pinned = stream.next_event("pinned", timeout=5)
        assert pinned["pinned"] == [0, 7, 10]  # 1 * 8 + 2
        applied = stream.next_event("applied", timeout=5)
        assert applied["op"] == "pin"
        session.unpin(2, 1)
        assert stream.next_event("pinned", timeout=5)["pinned"] == [0, 7]


def test_stream_ends_when_the_session_is_deleted(make_session: Callable[..., Session]) -> None:
    session = make_session(fps=120)
    with session.open_stream(fields=["observables"]) as stream:
        assert stream.next_frame(timeout=5) is not None
        session.delete()
        stream.wait_closed(timeout=5)
        assert stream.stream.close_code == 1000
        assert stream.status == "stopped"
        while stream.next_frame(timeout=5) is not None:
            pass
        assert stream.next_frame(timeout=1) is None


def test_stream_of_an_unknown_session_is_refused(make_session: Callable[..., Session]) -> None:
    session = make_session()
    ghost = Session(session.client, {**session.view, "id": "s999999", "stream_url": None})
    with pytest.raises(NotFoundError) as err:
        next(ghost.iter_frames(timeout=5))
    assert (err.value.status, err.value.code, err.value.field) == (404, "not_found", "id")


def test_ended_session_stream_gives_its_last_frame(make_session: Callable[..., Session]) -> None:
    session = make_session(mode="batch")
    session.wait(timeout=10)
    frames = list(session.iter_frames(timeout=5))
    assert [f.step for f in frames] == [2000]
    check_full_frame(frames[0], session.particles)
    wait_until(lambda: session.info()["clients"] == 0)
