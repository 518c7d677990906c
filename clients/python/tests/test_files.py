"""Recorded files of a session, and the run catalogue."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest
from helpers import small_spec

from telar_client import Client, ConflictError, NotFoundError, Session


@pytest.fixture
def recorded(make_session: Callable[..., Session]) -> Session:
    session = make_session(mode="batch", record=True)
    session.wait(timeout=10)
    assert session.status == "finished" and session.recording
    return session


def test_download_recorded_files(recorded: Session, tmp_path: Path) -> None:
    series = recorded.download("series.csv", tmp_path)
    assert series == tmp_path / "series.csv"
    lines = series.read_text().splitlines()
    header = lines[0].split(",")
    assert header[:4] == ["step", "time", "kinetic", "elastic"]
    assert {"force_net_x", "force_net_y", "force_net_z", "wind_velocity_z"} <= set(header)
    rows = [dict(zip(header, line.split(","))) for line in lines[1:]]
    assert len(rows) == 21  # 0.2 s recorded every 0.01 s, and step 0
    assert [int(r["step"]) for r in rows] == list(range(0, 2001, 100))

    xyz = recorded.download("trajectory.xyz", tmp_path / "cloth.xyz").read_text().splitlines()
    assert xyz[0] == "64" and xyz[1].startswith("Properties=species:S:1:pos:R:3")
    assert len(xyz) == 21 * (2 + 64)

    summary = json.loads(recorded.file("summary.json"))
    assert summary["status"] == "finished"
    assert summary["steps"] == 2000 and summary["frames"] == 21 and summary["particles"] == 64
    assert summary["final_observables"]["step"] == 2000

    log = json.loads(recorded.file("session.json"))
    assert log["spec"]["grid"]["nx"] == 8


def test_summary_is_not_ready_while_a_recording_runs(make_session: Callable[..., Session]) -> None:
    session = make_session(record=True)  # a realtime recording, which runs until deleted
    with pytest.raises(ConflictError) as err:
        session.file("summary.json")
    assert (err.value.status, err.value.code) == (409, "not_ready")


def test_unrecorded_session_has_its_log_but_no_recording(make_session: Callable[..., Session]) -> None:
    session = make_session(mode="batch")
    session.wait(timeout=10)
    assert session.file("hashes.csv").decode().startswith("step,time,state_hash\n")
    with pytest.raises(NotFoundError) as err:
        session.file("series.csv")
    assert err.value.code == "not_found"


def test_runs_catalogue(client: Client, recorded: Session, tmp_path: Path) -> None:
    page = client.runs(kind="session", limit=500)
    ids = [r.id for r in page.runs]
    assert recorded.id in ids
    assert all(r.kind == "session" for r in page.runs)
    assert client.runs(kind="session", mode="realtime", limit=500).runs  # some realtime ones too
    assert all(r.mode == "batch" for r in client.runs(mode="batch", limit=500).runs)

    run = client.run(recorded.id)
    assert run.kind == "session" and run.mode == "batch" and run.status == "finished"
    assert run.spec is not None and run.spec["grid"]["nx"] == 8
    assert run.ended is not None
    assert {"series.csv", "trajectory.xyz", "summary.json"} <= set(run.files)
    assert run.download("series.csv", tmp_path).read_bytes() == recorded.file("series.csv")
    assert recorded.id in [r.id for r in client.iter_runs(kind="session", page_size=2)]
    assert run.download_cache("last.obj", tmp_path).read_text().lstrip().startswith(("v ", "#", "o "))


def test_runs_pages(client: Client, make_session: Callable[..., Session]) -> None:
    for _ in range(3):
        make_session(small_spec(nx=3, ny=3), mode="batch")
    first = client.runs(limit=2)
    assert len(first.runs) == 2 and first.next_cursor
    second = client.runs(limit=2, cursor=first.next_cursor)
    assert not {r.id for r in first.runs} & {r.id for r in second.runs}
