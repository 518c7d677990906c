"""Sessions over REST: create, list, show, the latest frame, fork, restore, replay, delete."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from helpers import small_spec, wait_until

from telar_client import Client, Frame, NotFoundError, RealtimeWarning, Session, ValidationError


def test_create_show_list_delete(client: Client, make_session: Callable[..., Session]) -> None:
    session = make_session(small_spec(nx=8, ny=6), fps=60, speed=0.5)
    assert session.id.startswith("s")
    assert (session.nx, session.ny, session.particles) == (8, 6, 48)
    assert session.mode == "realtime"
    assert session.status == "running"
    assert session.pinned == [0, 7]  # top_corners: (0, 0) and (nx - 1, 0)
    assert session.view["speed"] == 0.5 and session.view["fps"] == 60
    assert session.stream_url.startswith("ws://127.0.0.1:") and session.stream_url.endswith(
        f"/sessions/{session.id}/stream"
    )

    again = client.session(session.id)
    assert again.id == session.id and again.particles == 48
    assert session.id in [s.id for s in client.sessions()]
    wait_until(lambda: session.info()["step"] > 0)
    assert session.latest is not None and session.latest["step"] == session.step

    deleted = session.delete()
    assert deleted["id"] == session.id and deleted["status"] == "stopped"
    with pytest.raises(NotFoundError):
        session.info()
    assert session.id not in [s.id for s in client.sessions()]


def test_create_from_a_spec_file(client: Client, make_session: Callable[..., Session], tmp_path: Path) -> None:
    path = tmp_path / "cloth.json"
    path.write_text(json.dumps(small_spec(nx=5, ny=4)))
    session = client.create_session(path, mode="batch")
    make_session.track(session)  # type: ignore[attr-defined]
    assert (session.nx, session.ny, session.mode) == (5, 4, "batch")
    session.wait(timeout=10)
    assert session.status == "finished" and session.step == 2000  # 0.2 s at dt = 1e-4


def test_latest_frame_over_rest(make_session: Callable[..., Session]) -> None:
    session = make_session()
    wait_until(lambda: session.info()["step"] > 0)
    frame = session.frame()
    assert isinstance(frame, Frame)
    assert frame.positions is not None and frame.strain_energy is not None
    assert frame.positions.shape == (session.particles, 3) and frame.positions.dtype == np.float32
    assert frame.strain_energy.shape == (session.particles,) and frame.strain_energy.dtype == np.float32
    assert frame.observables is not None and frame.observables["step"] == frame.step
    assert frame.time == pytest.approx(frame.step * 1e-4)
    assert frame.state_hash is not None and len(frame.state_hash) == 16
    int(frame.state_hash, 16)
    # The shares of the elastic energy add up to the observable (to single precision).
    assert float(frame.strain_energy.sum()) == pytest.approx(frame.observables["elastic"], rel=1e-4, abs=1e-6)
    # The pinned top corners have not moved from their rest positions.
    assert frame.positions[0].tolist() == [0.0, 0.0, 0.0]
    assert frame.positions[7].tolist() == pytest.approx([0.7, 0.0, 0.0])
    # Gravity has pulled the free bottom row down from its rest height of -0.7 m.
    assert float(frame.positions[-1, 1]) < -0.7
    time.sleep(0.1)
    assert session.frame().step > frame.step


def test_fork_and_replay_of_a_batch_session(client: Client, make_session: Callable[..., Session]) -> None:
    original = make_session(mode="batch", record=True)
    original.wait(timeout=10)
    assert original.status == "finished"
    steps = [int(line.split(",")[0]) for line in original.file("hashes.csv").decode().splitlines()[1:]]
    assert steps[:3] == [0, 100, 200] and steps[-1] == 2000 and len(steps) == 21

    fork = original.fork(at_step=1000)
    make_session.track(fork)  # type: ignore[attr-defined]
    assert fork.view["fork_of"]["id"] == original.id and fork.view["fork_of"]["at_step"] == 1000
    fork.wait(timeout=10)
    assert fork.view["replay"]["mismatched"] == 0 and fork.view["replay"]["checked"] == 1

    replay = original.replay()
    make_session.track(replay)  # type: ignore[attr-defined]
    assert replay.view["replay_of"] == original.id
    replay.wait(timeout=10)
    check = replay.view["replay"]
    assert check["expected"] == 21 and check["checked"] == 21 and check["mismatched"] == 0
    assert check["first_mismatch"] is None
    assert replay.frame().state_hash == original.frame().state_hash


def test_restore_from_the_checkpoint_written_at_delete(client: Client, make_session: Callable[..., Session]) -> None:
    original = make_session()
    wait_until(lambda: original.info()["step"] > 500)
    original.delete()
    restored = original.restore(fps=120)
    make_session.track(restored)  # type: ignore[attr-defined]
    assert restored.view["restore_of"]["id"] == original.id
    assert restored.step == restored.view["restore_of"]["step"] > 500
    wait_until(lambda: restored.info()["step"] > restored.view["restore_of"]["step"])


def test_a_realtime_session_that_cannot_keep_up_warns_or_is_refused(
    client: Client, make_session: Callable[..., Session]
) -> None:
    easy = make_session(small_spec(), fps=30)
    estimate = easy.realtime_estimate
    assert estimate is not None and estimate["keeps_up"] and estimate["needed_steps_per_second"] == 1e4
    assert easy.warnings == []
    # 48 x 48 particles at dt = 1 us: a million steps a second of wall time.
    hard = small_spec(48, 48, integrator={"method": "beeman", "dt": 1e-6})
    with pytest.warns(RealtimeWarning, match="needs 1.000e6 steps a second"):
        slow = client.create_session(hard, fps=30)
    make_session.track(slow)  # type: ignore[attr-defined]
    assert slow.realtime_estimate is not None and not slow.realtime_estimate["keeps_up"]
    with pytest.raises(ValidationError) as err:
        client.create_session(hard, fps=30, strict_realtime=True)
    assert err.value.code == "cannot_keep_up" and err.value.field == "strict_realtime"
    batch = make_session(small_spec(), mode="batch")
    assert batch.realtime_estimate is None
