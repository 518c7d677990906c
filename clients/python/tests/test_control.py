"""Live control over REST: pause, resume, wind, pins, drag, reset."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pytest
from helpers import small_spec, wait_until

from telar_client import Session


def test_pause_stops_and_resume_restarts(make_session: Callable[..., Session]) -> None:
    session = make_session(fps=120)
    wait_until(lambda: session.info()["step"] > 0)
    ack = session.pause()
    assert (ack.op, ack.status) == ("pause", "paused")
    view = session.info()
    assert view["status"] == "paused"
    assert view["step"] == ack.step  # the pause ends the frame it falls in
    time.sleep(0.3)
    assert session.info()["step"] == ack.step
    assert session.frame().step == ack.step
    assert session.pause().status == "paused"  # pausing a paused session does nothing

    ack = session.resume()
    assert (ack.op, ack.status) == ("resume", "running")
    wait_until(lambda: session.info()["step"] > ack.step)
    assert session.status == "running"


def test_wind_reaches_the_observables(make_session: Callable[..., Session]) -> None:
    session = make_session(fps=120)
    wait_until(lambda: session.info()["step"] > 0)
    assert session.frame().observables["wind_velocity"] == [0.0, 0.0, 0.0]  # type: ignore[index]
    ack = session.set_wind(velocity=[2.0, 0.0, 1.0], viscosity=0.5)
    assert ack.op == "wind" and ack.status == "running"
    frame = wait_until(lambda: (f := session.frame()).step > ack.step and f)
    assert frame.observables["wind_velocity"] == [2.0, 0.0, 1.0]
    # The wind pushes the cloth out of its plane (z = 0 at rest).
    wait_until(lambda: float(np.abs(session.frame().positions[:, 2]).max()) > 1e-3)  # type: ignore[index]
    assert session.set_wind().op == "wind"  # {} changes nothing and is still acknowledged


def test_pin_holds_a_particle_and_unpin_frees_it(make_session: Callable[..., Session]) -> None:
    session = make_session(small_spec(pins={"preset": "top_edge"}), fps=120)
    assert session.pinned == list(range(8))
    i, j = 3, 5
    index = session.flat_index(i, j)
    ack = session.pin(i, j)
    assert ack.op == "pin"
    assert index in session.info()["pinned"]
    # A frame published after the pin: the particle is held from there on.
    wait_until(lambda: session.frame().step > ack.step)
    held = session.frame().positions[index].copy()  # type: ignore[index]
    time.sleep(0.25)
    assert session.frame().positions[index].tolist() == held.tolist()  # type: ignore[index]

    ack = session.unpin(i, j)
    assert ack.op == "unpin"
    assert index not in session.info()["pinned"]


def test_drag_pulls_toward_its_target_and_release_lets_go(make_session: Callable[..., Session]) -> None:
    session = make_session(small_spec(pins={"preset": "top_edge"}), fps=120)
    i, j = 4, 7
    index = session.flat_index(i, j)
    wait_until(lambda: session.info()["step"] > 0)
    start = session.frame().positions[index].copy()  # type: ignore[index]
    target = [float(start[0]), float(start[1]), 0.4]
    ack = session.drag(i, j, target)
    assert ack.op == "drag" and ack.status == "running"
    wait_until(lambda: float(session.frame().positions[index, 2]) > 0.1, timeout=5)  # type: ignore[index]
    ack = session.release(i, j)
    assert ack.op == "release"
    assert session.release(i, j).op == "release"  # releasing a free particle does nothing


def test_reset_starts_afresh(make_session: Callable[..., Session]) -> None:
    session = make_session(fps=120)
    wait_until(lambda: session.info()["step"] > 100)
    session.pin(3, 3)
    ack = session.reset()
    assert (ack.op, ack.step) == ("reset", 0)
    assert session.info()["pinned"] == [0, 7]  # the spec's pins only


def test_session_keeps_stepping_after_a_reset(make_session: Callable[..., Session]) -> None:
    session = make_session(fps=120)
    wait_until(lambda: session.info()["step"] > 6000)  # past the first rate window (0.5 s)
    assert session.reset().step == 0
    time.sleep(1.0)
    before = session.info()["step"]
    wait_until(lambda: session.info()["step"] > before, timeout=3)
    assert session.pause().status == "paused"
