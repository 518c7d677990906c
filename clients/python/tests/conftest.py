"""Fixtures: a real ``telar serve`` on a free port, and clients of it.

The server binary is ``$TELAR_BIN``, by default ``target/debug/telar`` of
the repository this folder belongs to (three levels above it).
"""

from __future__ import annotations

import os
import secrets
import socket
import subprocess
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import pytest
from helpers import small_spec

from telar_client import Client, Session, TelarError

REPO_ROOT = Path(__file__).resolve().parent.parents[2]
DEFAULT_BIN = REPO_ROOT / "target" / "debug" / "telar"


@dataclass
class Server:
    """A running ``telar serve``."""

    url: str
    data_dir: Path
    log: Path
    process: subprocess.Popen[bytes]


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start_server(binary: Path, base: Path, extra: list[str], env: dict[str, str] | None = None) -> Server:
    data_dir = base / "data"
    data_dir.mkdir(parents=True)
    log = base / "server.log"
    port = _free_port()
    url = f"http://127.0.0.1:{port}"
    cmd = [
        str(binary),
        "serve",
        "--addr",
        f"127.0.0.1:{port}",
        "--data-dir",
        str(data_dir),
        "--study-threads",
        "2",
        *extra,
    ]
    with log.open("wb") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env={**os.environ, **(env or {})})
    deadline = time.monotonic() + 30
    while True:
        if proc.poll() is not None:
            raise RuntimeError(f"telar serve exited with {proc.returncode}:\n{log.read_text(errors='replace')}")
        try:
            if httpx.get(url + "/healthz", timeout=1).status_code == 200:
                return Server(url=url, data_dir=data_dir, log=log, process=proc)
        except httpx.TransportError:
            pass
        if time.monotonic() > deadline:
            proc.kill()
            raise RuntimeError(f"telar serve did not answer /healthz within 30 s:\n{log.read_text(errors='replace')}")
        time.sleep(0.05)


def _stop_server(server: Server) -> None:
    server.process.terminate()
    try:
        server.process.wait(timeout=15)
    except subprocess.TimeoutExpired:
        server.process.kill()
        server.process.wait(timeout=5)


@pytest.fixture(scope="session")
def telar_bin() -> Path:
    """The server binary under test."""
    binary = Path(os.environ.get("TELAR_BIN", str(DEFAULT_BIN)))
    if not binary.is_file():
        pytest.fail(f"no telar binary at {binary}: build it (cargo build) or set TELAR_BIN")
    return binary


@pytest.fixture(scope="session")
def server(telar_bin: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A ``telar serve`` without auth, for the whole test run."""
    srv = _start_server(telar_bin, tmp_path_factory.mktemp("telar"), [])
    yield srv
    _stop_server(srv)


@pytest.fixture(scope="session")
def admin_token() -> str:
    """The admin token of :func:`auth_server`."""
    return "telar_admin_" + secrets.token_hex(24)


@pytest.fixture(scope="session")
def auth_server(telar_bin: Path, tmp_path_factory: pytest.TempPathFactory, admin_token: str) -> Iterator[Server]:
    """A ``telar serve --auth tokens`` whose admin token is :func:`admin_token`."""
    srv = _start_server(
        telar_bin,
        tmp_path_factory.mktemp("telar-auth"),
        ["--auth", "tokens", "--rate-limit", "0"],
        env={"TELAR_ADMIN_TOKEN": admin_token},
    )
    yield srv
    _stop_server(srv)


@pytest.fixture(scope="session")
def client(server: Server) -> Iterator[Client]:
    """A client of :func:`server`."""
    with Client(server.url, timeout=30) as c:
        yield c


@pytest.fixture
def make_session(client: Client) -> Iterator[Callable[..., Session]]:
    """Create sessions (``make_session(spec=None, **options)``) that are deleted after the test."""
    made: list[Session] = []

    def make(spec: dict[str, Any] | None = None, **options: Any) -> Session:
        options.setdefault("fps", 120)
        session = client.create_session(spec or small_spec(), **options)
        made.append(session)
        return session

    make.track = made.append  # type: ignore[attr-defined]
    yield make
    for session in made:
        try:
            session.delete()
        except TelarError:
            pass
