"""A :class:`Session` of the server and its controls."""

from __future__ import annotations

import os
import time as _time
from collections.abc import AsyncIterator, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ._util import drop_none, segment
from .errors import TelarTimeoutError
from .frame import Frame
from .models import Ack
from .stream import BlockingStream, EventCallback, StreamConnector

if TYPE_CHECKING:
    from .client import Client

__all__ = ["Session", "LIVE_STATUSES", "ENDED_STATUSES"]

LIVE_STATUSES = ("running", "paused")
"""The statuses of a session that still takes controls."""

ENDED_STATUSES = ("finished", "diverged", "stopped")
"""The final statuses of a session."""


def _vec(v: Sequence[float]) -> list[float]:
    return [float(x) for x in v]


class Session:
    """One session of the server: a cloth stepped on its own worker.

    Get one from :meth:`Client.create_session`, :meth:`Client.session` or
    :meth:`Client.sessions`. Its ``view`` is the server's ``SessionView`` as of
    the last request that returned it; :meth:`info` fetches it again. The
    properties read that cached view.
    """

    def __init__(self, client: Client, view: Mapping[str, Any]) -> None:
        self._client = client
        self.view: dict[str, Any] = dict(view)
        self.id: str = str(view["id"])

    def __repr__(self) -> str:
        return f"Session({self.id!r}, status={self.view.get('status')!r}, step={self.view.get('step')!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Session) and other.id == self.id and other._client is self._client

    def __hash__(self) -> int:
        return hash(self.id)

    @property
    def client(self) -> Client:
        """The client this session was reached through."""
        return self._client

    @property
    def path(self) -> str:
        """The session's REST path, ``/api/v1/sessions/{id}``."""
        return f"/api/v1/sessions/{segment(self.id)}"

    # -- the cached view -----------------------------------------------------

    @property
    def status(self) -> str:
        """``running``, ``paused``, ``finished``, ``diverged`` or ``stopped`` (cached)."""
        return str(self.view["status"])

    @property
    def step(self) -> int:
        """Step of the latest published frame (cached)."""
        return int(self.view["step"])

    @property
    def time(self) -> float:
        """Simulated time of the latest published frame, s (cached)."""
        return float(self.view["time"])

    @property
    def mode(self) -> str:
        """``realtime`` or ``batch``."""
        return str(self.view["mode"])

    @property
    def nx(self) -> int:
        """Particles along i."""
        return int(self.view["nx"])

    @property
    def ny(self) -> int:
        """Particles along j."""
        return int(self.view["ny"])

    @property
    def particles(self) -> int:
        """The particle count, ``nx * ny``."""
        return int(self.view["particles"])

    @property
    def realtime_estimate(self) -> dict[str, Any] | None:
        """A realtime session's estimate at creation of whether it keeps up, or ``None``.

        Keys: ``needed_steps_per_second`` (speed / dt),
        ``measured_steps_per_second`` (a copy of the cloth stepped on the
        server), ``factor`` (measured / needed), ``keeps_up``, ``threads``,
        ``needed_particle_steps_per_second``.
        """
        estimate = self.view.get("realtime_estimate")
        return dict(estimate) if estimate is not None else None

    @property
    def warnings(self) -> list[str]:
        """What the server warned of when it made or last showed the session (cached)."""
        return [str(w) for w in self.view.get("warnings", [])]

    @property
    def pinned(self) -> list[int]:
        """Flat indices ``j * nx + i`` of the pinned particles (cached)."""
        return list(self.view.get("pinned", []))

    @property
    def recording(self) -> bool:
        """Whether the session records its files."""
        return bool(self.view.get("recording", False))

    @property
    def latest(self) -> dict[str, Any] | None:
        """Observables of the latest published frame (cached), or ``None`` before the first."""
        latest = self.view.get("latest")
        return dict(latest) if isinstance(latest, Mapping) else None

    @property
    def ended(self) -> bool:
        """Whether the cached status is a final one."""
        return self.status in ENDED_STATUSES

    def flat_index(self, i: int, j: int) -> int:
        """The flat index ``j * nx + i`` of grid point ``(i, j)``."""
        return j * self.nx + i

    # -- REST ------------------------------------------------------------------

    def info(self) -> dict[str, Any]:
        """Fetch the session's view (``GET /api/v1/sessions/{id}``), cache it and return it."""
        self.view = dict(self._client.request_json("GET", self.path))
        return self.view

    def refresh(self) -> Session:
        """Fetch the view again (see :meth:`info`) and return this session."""
        self.info()
        return self

    def wait(self, timeout: float | None = None, *, interval: float = 0.1) -> Session:
        """Poll until the session has ended (``finished``, ``diverged``, ``stopped``).

        Raises:
            TelarTimeoutError: it was still live after ``timeout`` seconds.
        """
        deadline = None if timeout is None else _time.monotonic() + timeout
        while True:
            if self.info()["status"] in ENDED_STATUSES:
                return self
            if deadline is not None and _time.monotonic() >= deadline:
                raise TelarTimeoutError(f"session {self.id} still {self.status} after {timeout} s")
            _time.sleep(interval)

    def delete(self) -> dict[str, Any]:
        """Delete the session (``DELETE``): ``{"id", "status", "step"}`` with its final status."""
        result: dict[str, Any] = self._client.request_json("DELETE", self.path)
        return result

    def _ack(self, method: str, suffix: str, body: Any = None) -> Ack:
        return Ack.from_json(self._client.request_json(method, self.path + suffix, json=body))

    def pause(self) -> Ack:
        """Stop stepping; the session becomes ``paused``."""
        return self._ack("POST", "/pause")

    def resume(self) -> Ack:
        """Step again; the session becomes ``running``."""
        return self._ack("POST", "/resume")

    def reset(self) -> Ack:
        """Start afresh from the spec: step 0, its pins and wind, no drags."""
        return self._ack("POST", "/reset")

    def set_wind(
        self,
        velocity: Sequence[float] | None = None,
        viscosity: float | None = None,
        gusts: bool | None = None,
    ) -> Ack:
        """Change the fluid's velocity (m/s), viscosity (kg/s) or gusts; what is ``None`` stays."""
        body = drop_none(velocity=_vec(velocity) if velocity is not None else None, viscosity=viscosity, gusts=gusts)
        return self._ack("PUT", "/wind", body)

    def pin(self, i: int, j: int) -> Ack:
        """Hold particle ``(i, j)`` fixed where it is now."""
        return self._ack("POST", "/pins", {"i": i, "j": j})

    def unpin(self, i: int, j: int) -> Ack:
        """Free particle ``(i, j)``."""
        return self._ack("DELETE", f"/pins/{segment(i)}/{segment(j)}")

    def drag(self, i: int, j: int, target: Sequence[float]) -> Ack:
        """Pull particle ``(i, j)`` toward ``target`` (m) until released."""
        return self._ack("POST", "/drag", {"i": i, "j": j, "target": _vec(target)})

    def release(self, i: int, j: int) -> Ack:
        """Let go of the dragged particle ``(i, j)``."""
        return self._ack("DELETE", f"/drag/{segment(i)}/{segment(j)}")

    def fork(
        self,
        at_step: int,
        *,
        mode: str | None = None,
        speed: float | None = None,
        fps: float | None = None,
        threads: int | None = None,
    ) -> Session:
        """A new live session from this one's state at ``at_step`` (a step it published a frame at)."""
        body = drop_none(at_step=at_step, mode=mode, speed=speed, fps=fps, threads=threads)
        return Session(self._client, self._client.request_json("POST", self.path + "/fork", json=body))

    def restore(
        self,
        *,
        mode: str | None = None,
        speed: float | None = None,
        fps: float | None = None,
        threads: int | None = None,
    ) -> Session:
        """A new live session from this one's newest checkpoint (raises ``ConflictError`` ``no_checkpoint``)."""
        body = drop_none(mode=mode, speed=speed, fps=fps, threads=threads)
        return Session(self._client, self._client.request_json("POST", self.path + "/restore", json=body))

    def replay(self, *, mode: str | None = None, threads: int | None = None) -> Session:
        """Run this session again from its log, as a new session (see :meth:`Client.replay`)."""
        return self._client.replay(self.id, mode=mode, threads=threads)

    def frame(self) -> Frame:
        """The latest frame over REST (``GET .../frame``): positions, strain energy, observables."""
        return Frame.from_json(self._client.request_json("GET", self.path + "/frame"))

    def file(self, name: str) -> bytes:
        """The content of one of the session's files (``trajectory.xyz``, ``series.csv``, ``summary.json``, ...)."""
        return self._client.get_bytes(f"{self.path}/files/{segment(name)}")

    def download(self, name: str, path: str | os.PathLike[str] | None = None) -> Path:
        """Save one of the session's files to ``path`` (a file, a folder, or ``None`` for ``./name``)."""
        return self._client.download(f"{self.path}/files/{segment(name)}", path, name=name)

    def ticket(self) -> dict[str, Any]:
        """A single-use stream ticket (``{"ticket", "expires_in", "stream"}``), for browsers."""
        result: dict[str, Any] = self._client.request_json("POST", self.path + "/ticket", json={})
        return result

    # -- the stream ------------------------------------------------------------

    @property
    def stream_url(self) -> str:
        """The stream's ``ws://`` URL: the view's ``stream_url`` when the replica advertises one."""
        absolute = self.view.get("stream_url")
        if isinstance(absolute, str) and absolute:
            return absolute
        return self._client.ws_url(self.path + "/stream")

    def stream(
        self,
        every: int | None = None,
        max_fps: float | None = None,
        fields: str | Iterable[str] | None = None,
        *,
        queue_size: int = 256,
        on_event: EventCallback | None = None,
    ) -> StreamConnector:
        """Open the WebSocket stream (asyncio): ``async with session.stream(...) as stream:``.

        ``every``, ``max_fps`` and ``fields`` are sent as a ``subscribe``
        before the stream is handed over, when any is given.
        """
        return StreamConnector(
            self.stream_url,
            headers=self._client.stream_headers,
            open_timeout=self._client.stream_open_timeout,
            queue_size=queue_size,
            on_event=on_event,
            every=every,
            max_fps=max_fps,
            fields=fields,
        )

    def open_stream(
        self,
        every: int | None = None,
        max_fps: float | None = None,
        fields: str | Iterable[str] | None = None,
        *,
        queue_size: int = 256,
        on_event: EventCallback | None = None,
    ) -> BlockingStream:
        """Open the WebSocket stream for blocking code: ``with session.open_stream(...) as stream:``."""
        return BlockingStream(
            self.stream_url,
            headers=self._client.stream_headers,
            open_timeout=self._client.stream_open_timeout,
            queue_size=queue_size,
            on_event=on_event,
            every=every,
            max_fps=max_fps,
            fields=fields,
        )

    async def frames(
        self,
        every: int | None = None,
        max_fps: float | None = None,
        fields: str | Iterable[str] | None = None,
        *,
        timeout: float | None = None,
    ) -> AsyncIterator[Frame]:
        """``async for frame in session.frames(...)``: the session's frames over the stream.

        The stream opens on the first iteration and closes when the
        generator is closed: at once when the stream ends, or, after a
        ``break``, when the generator is finalised (wrap it in
        ``contextlib.aclosing`` to close it at once, or use :meth:`stream`).
        ``timeout`` bounds each wait.
        """
        async with self.stream(every, max_fps, fields) as stream:
            async for frame in stream.frames(timeout):
                yield frame

    def iter_frames(
        self,
        every: int | None = None,
        max_fps: float | None = None,
        fields: str | Iterable[str] | None = None,
        *,
        timeout: float | None = 30.0,
    ) -> Iterator[Frame]:
        """``for frame in session.iter_frames(...)``: the blocking form of :meth:`frames`.

        The stream runs on a private event loop in a background thread and is
        closed when the loop ends or the generator is closed.
        """
        with self.open_stream(every, max_fps, fields) as stream:
            yield from stream.frames(timeout)
