"""A session's WebSocket stream (``api/stream.md``), async and blocking.

:class:`Stream` is the asyncio side: it reads every message on a task of
its own, pairs each binary frame with the ``observables`` message that
follows it into one :class:`~telar_client.frame.Frame`, matches ``ack`` and
``error`` answers to the ``control`` messages that asked for them, and
keeps the ``status``, ``applied``, ``pinned`` and ``topology`` events in a
queue. :class:`BlockingStream` runs a :class:`Stream` on a private event
loop in a background thread, for code that does not use asyncio.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import itertools
import json
import threading
import warnings
from collections.abc import AsyncIterator, Callable, Coroutine, Generator, Iterable, Iterator, Mapping, Sequence
from types import TracebackType
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt
from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidStatus

from .codec import HEADER_BYTES, MAGIC, VERSION, decode_frame
from .errors import (
    ControlError,
    ProtocolError,
    StreamClosedError,
    StreamError,
    SubscribeError,
    TelarConnectionError,
    TelarTimeoutError,
    error_from_status,
)
from .frame import Frame
from .models import Ack, Subscription

__all__ = [
    "PROTOCOL",
    "FIELDS",
    "EventCallback",
    "Stream",
    "StreamConnector",
    "BlockingStream",
    "subscribe_message",
    "control_message",
]

PROTOCOL = 1
"""The stream protocol version this client speaks."""

FIELDS: tuple[str, ...] = ("positions", "strain_energy", "observables")
"""The parts of a frame a subscription can ask for."""

EventCallback = Callable[[dict[str, Any]], None]
"""Called with each event message (``status``, ``applied``, ``pinned``, ...)."""

_END = object()
_MAX_MESSAGE = 1 << 26  # a 1 048 576-particle frame is 16 MiB
_T = TypeVar("_T")


def _close_info(ws: ClientConnection) -> tuple[int | None, str | None]:
    """The close code and reason of a closed connection (on websockets 13.0 too)."""
    protocol = getattr(ws, "protocol", None)
    code = getattr(ws, "close_code", getattr(protocol, "close_code", None))
    reason = getattr(ws, "close_reason", getattr(protocol, "close_reason", None))
    return code, reason


def _field_list(fields: str | Iterable[str]) -> list[str]:
    return [fields] if isinstance(fields, str) else list(fields)


def subscribe_message(
    every: int | None = None, max_fps: float | None = None, fields: str | Iterable[str] | None = None
) -> dict[str, Any]:
    """The ``subscribe`` message for these settings; what is ``None`` is left out."""
    msg: dict[str, Any] = {"type": "subscribe"}
    if every is not None:
        msg["every"] = every
    if max_fps is not None:
        msg["max_fps"] = max_fps
    if fields is not None:
        msg["fields"] = _field_list(fields)
    return msg


def _jsonable(value: Any) -> Any:
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return value.tolist()
    if isinstance(value, tuple):
        return [_jsonable(v) for v in value]
    return value


def control_message(op: str, msg_id: Any = None, **fields: Any) -> dict[str, Any]:
    """The ``control`` message for operation ``op``; fields that are ``None`` are left out."""
    control: dict[str, Any] = {"op": op}
    control.update({k: _jsonable(v) for k, v in fields.items() if v is not None})
    msg: dict[str, Any] = {"type": "control", "control": control}
    if msg_id is not None:
        msg["id"] = msg_id
    return msg


class Stream:
    """An open WebSocket stream of one session (asyncio).

    Open one with :meth:`Stream.open` (or ``session.stream(...)``), use it as
    an ``async with`` block, and read frames with ``async for frame in
    stream.frames()`` or :meth:`next_frame`.

    Attributes:
        hello: the server's ``hello`` message, as sent.
        session_id: the session's id.
        particles: the session's particle count, the ``n`` of every frame.
        nx: particles along i (a mesh's vertex count).
        ny: particles along j (1 for a mesh).
        mode: ``realtime`` or ``batch``.
        status: the session's status, kept up to date from ``status`` events.
        pinned: flat indices of the pinned particles, from ``pinned`` events.
        broken_springs: springs broken so far, from ``topology`` events.
        triangles: the render mesh, ``(m, 3)`` flat particle indices.
        step: the step of the last frame received (the hello's at first).
        subscription: the subscription in force, as last confirmed.
        frames_dropped: frames this client dropped because its own queue was
            full (the consumer fell ``queue_size`` frames behind).
        close_code: the WebSocket close code once closed, else ``None``.
        close_reason: the close reason once closed, else ``None``.
    """

    def __init__(
        self,
        ws: ClientConnection,
        hello: dict[str, Any],
        *,
        queue_size: int = 256,
        on_event: EventCallback | None = None,
    ) -> None:
        self._ws = ws
        self.hello = hello
        self.session_id: str = str(hello.get("session", ""))
        grid = hello.get("grid") or {}
        self.nx: int = int(grid.get("nx", 0))
        self.ny: int = int(grid.get("ny", 0))
        self.particles: int = int(hello["particles"])
        self.mode: str = str(hello.get("mode", ""))
        self.status: str = str(hello.get("status", ""))
        self.pinned: list[int] = list(hello.get("pinned", []))
        self.broken_springs: int = int(hello.get("broken_springs", 0))
        self.triangles: npt.NDArray[np.int64] = self._triangles(hello.get("triangles", []))
        self.step: int = int(hello.get("step", 0))
        self.subscription = Subscription()
        self.frames_dropped = 0
        self.close_code: int | None = None
        self.close_reason: str | None = None
        self._fields = set(FIELDS)
        self._queue_size = max(1, queue_size)
        self._frames: asyncio.Queue[Any] = asyncio.Queue()
        self._events: asyncio.Queue[dict[str, Any]] = asyncio.Queue()
        self._on_event = on_event
        self._pending_binary: Frame | None = None
        self._pending: dict[int, asyncio.Future[Ack]] = {}
        self._sub_future: asyncio.Future[Subscription] | None = None
        self._sub_lock = asyncio.Lock()
        self._ids = itertools.count(1)
        self._fatal: BaseException | None = None
        self._exhausted = False
        self._closed = asyncio.Event()
        self._reader = asyncio.get_running_loop().create_task(self._read(), name=f"telar-stream-{self.session_id}")

    # -- opening and closing -------------------------------------------------

    @classmethod
    async def open(
        cls,
        url: str,
        *,
        headers: Mapping[str, str] | None = None,
        open_timeout: float | None = 10.0,
        queue_size: int = 256,
        on_event: EventCallback | None = None,
    ) -> Stream:
        """Connect to a stream URL (``ws://.../api/v1/sessions/{id}/stream``) and read its ``hello``.

        Raises:
            ApiError: the server refused the upgrade (404 no session, 401, 429...).
            ProtocolError: the first message is not a ``hello`` of protocol 1
                with the frame format this client decodes.
            TelarConnectionError: the server could not be reached.
            TelarTimeoutError: no connection or ``hello`` within ``open_timeout``.
        """
        try:
            ws = await connect(
                url,
                additional_headers=dict(headers or {}),
                open_timeout=open_timeout,
                max_size=_MAX_MESSAGE,
                compression=None,
            )
        except InvalidStatus as e:
            resp = e.response
            raise error_from_status(
                resp.status_code, bytes(resp.body or b""), method="GET", url=url, headers=dict(resp.headers.raw_items())
            ) from None
        except InvalidHandshake as e:
            raise StreamError(f"WebSocket handshake with {url} failed: {e}") from e
        except (TimeoutError, asyncio.TimeoutError) as e:
            raise TelarTimeoutError(f"no WebSocket connection to {url} within {open_timeout} s") from e
        except OSError as e:
            raise TelarConnectionError(f"cannot connect to {url}: {e}") from e
        try:
            raw = await asyncio.wait_for(ws.recv(), open_timeout)
        except (TimeoutError, asyncio.TimeoutError) as e:
            await ws.close()
            raise TelarTimeoutError(f"no hello from {url} within {open_timeout} s") from e
        except ConnectionClosed as e:
            code, reason = _close_info(ws)
            raise StreamClosedError(
                f"the stream closed before its hello: {e}", close_code=code, close_reason=reason
            ) from e
        try:
            hello = cls._check_hello(raw)
        except ProtocolError:
            await ws.close(1002, "unknown protocol")
            raise
        return cls(ws, hello, queue_size=queue_size, on_event=on_event)

    @staticmethod
    def _check_hello(raw: str | bytes) -> dict[str, Any]:
        if not isinstance(raw, str):
            raise ProtocolError("the stream's first message is binary, expected a hello")
        try:
            hello = json.loads(raw)
        except ValueError as e:
            raise ProtocolError(f"the stream's first message is not JSON: {e}") from e
        if not isinstance(hello, dict) or hello.get("type") != "hello":
            kind = hello.get("type") if isinstance(hello, dict) else type(hello).__name__
            raise ProtocolError(f"the stream's first message is {kind!r}, expected a hello")
        if hello.get("protocol") != PROTOCOL:
            raise ProtocolError(
                f"the server speaks stream protocol {hello.get('protocol')!r}; this client knows {PROTOCOL}"
            )
        fmt = hello.get("frame") or {}
        if (fmt.get("magic"), fmt.get("version"), fmt.get("header_bytes")) != (MAGIC.decode(), VERSION, HEADER_BYTES):
            raise ProtocolError(
                f"the server's frame format is {fmt!r}; this client reads TLRF version 1, 28-byte header"
            )
        if not isinstance(hello.get("particles"), int):
            raise ProtocolError("the hello has no particle count")
        return hello

    async def close(self) -> None:
        """Close the connection (code 1000) and wait for the reader to end."""
        await self._ws.close()
        await asyncio.shield(self._reader)

    @property
    def closed(self) -> bool:
        """Whether the connection has ended."""
        return self._closed.is_set()

    async def wait_closed(self, timeout: float | None = None) -> None:
        """Wait until the server closes the connection (or ``timeout`` s)."""
        try:
            await asyncio.wait_for(self._closed.wait(), timeout)
        except (TimeoutError, asyncio.TimeoutError):
            raise TelarTimeoutError(f"the stream of {self.session_id} did not close within {timeout} s") from None

    async def __aenter__(self) -> Stream:
        return self

    async def __aexit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        await self.close()

    # -- reading ---------------------------------------------------------------

    async def _read(self) -> None:
        try:
            async for msg in self._ws:
                if isinstance(msg, str):
                    self._on_text(msg)
                else:
                    self._on_binary(msg)
        except ConnectionClosed:
            pass
        except StreamError as e:
            self._fatal = e
            await self._ws.close(1002, "bad message")
        except Exception as e:  # a bug here must not hang the consumer
            self._fatal = e
            await self._ws.close(1011, "client error")
        finally:
            self._finish()

    def _finish(self) -> None:
        self.close_code, self.close_reason = _close_info(self._ws)
        if self._pending_binary is not None:
            self._emit(self._pending_binary)
            self._pending_binary = None
        end: BaseException | None = self._fatal
        if end is None and self.close_code not in (1000, 1001):
            end = StreamClosedError(
                f"the stream of {self.session_id} closed abnormally: "
                f"code {self.close_code}, reason {self.close_reason!r}",
                close_code=self.close_code,
                close_reason=self.close_reason,
            )
        if end is not None:
            self._frames.put_nowait(end)
        self._frames.put_nowait(_END)
        gone = StreamClosedError(
            f"the stream of {self.session_id} closed (code {self.close_code}) before answering",
            close_code=self.close_code,
            close_reason=self.close_reason,
        )
        for fut in self._pending.values():
            if not fut.done():
                fut.set_exception(gone)
        if self._sub_future is not None and not self._sub_future.done():
            self._sub_future.set_exception(gone)
        self._closed.set()

    @staticmethod
    def _triangles(flat: Sequence[int]) -> npt.NDArray[np.int64]:
        return np.asarray(flat, dtype=np.int64).reshape(-1, 3)

    def _emit(self, frame: Frame) -> None:
        self.step = frame.step
        while self._frames.qsize() >= self._queue_size:
            self._frames.get_nowait()
            self.frames_dropped += 1
        self._frames.put_nowait(frame)

    def _on_binary(self, data: bytes) -> None:
        frame = decode_frame(data, self.particles)
        if self._pending_binary is not None:
            # Its observables never came (the subscription changed meanwhile).
            self._emit(self._pending_binary)
            self._pending_binary = None
        if "observables" in self._fields:
            self._pending_binary = frame
        else:
            self._emit(frame)

    def _on_observables(self, msg: dict[str, Any]) -> None:
        pending, self._pending_binary = self._pending_binary, None
        if pending is not None and pending.step == msg.get("step"):
            self._emit(pending.with_observables(msg))
            return
        if pending is not None:
            self._emit(pending)
        self._emit(Frame.from_observables(msg, self.particles))

    def _on_text(self, text: str) -> None:
        try:
            msg = json.loads(text)
        except ValueError as e:
            raise ProtocolError(f"the server sent a text message that is not JSON: {e}") from e
        if not isinstance(msg, dict):
            raise ProtocolError(f"the server sent a JSON {type(msg).__name__}, expected an object")
        kind = msg.get("type")
        if kind == "observables":
            self._on_observables(msg)
        elif kind == "ack":
            fut = self._pending.pop(msg.get("id"), None)  # type: ignore[arg-type]
            if fut is not None and not fut.done():
                fut.set_result(Ack.from_json(msg))
        elif kind == "subscribed":
            self.subscription = Subscription.from_json(msg)
            self._fields = set(self.subscription.fields)
            if "observables" not in self._fields and self._pending_binary is not None:
                self._emit(self._pending_binary)
                self._pending_binary = None
            if self._sub_future is not None and not self._sub_future.done():
                self._sub_future.set_result(self.subscription)
        elif kind == "error":
            self._on_error(msg)
        else:
            self._on_event_message(msg)

    def _on_error(self, msg: dict[str, Any]) -> None:
        key = msg.get("id")
        fut = self._pending.pop(key, None) if isinstance(key, int) else None
        if fut is not None:
            if not fut.done():
                fut.set_exception(ControlError.from_message(msg))
            return
        sub = self._sub_future
        if key is None and msg.get("code") != "lagged" and sub is not None and not sub.done():
            sub.set_exception(SubscribeError.from_message(msg))
            return
        self._on_event_message(msg)

    def _on_event_message(self, msg: dict[str, Any]) -> None:
        kind = msg.get("type")
        if kind == "status" and isinstance(msg.get("status"), str):
            self.status = msg["status"]
        elif kind == "pinned" and isinstance(msg.get("pinned"), list):
            self.pinned = list(msg["pinned"])
        elif kind == "topology":
            self.triangles = self._triangles(msg.get("triangles", []))
            self.broken_springs = int(msg.get("broken_springs", self.broken_springs))
        while self._events.qsize() >= 1024:
            self._events.get_nowait()
        self._events.put_nowait(msg)
        if self._on_event is not None:
            try:
                self._on_event(msg)
            except Exception as e:  # a callback's bug must not stop the stream
                warnings.warn(f"telar stream event callback raised {e!r}", RuntimeWarning, stacklevel=1)

    async def next_frame(self, timeout: float | None = None) -> Frame | None:
        """The next frame, or ``None`` once the stream has ended normally.

        Raises:
            TelarTimeoutError: no frame within ``timeout`` seconds.
            FrameFormatError: a binary frame was malformed (the stream is then closed).
            StreamClosedError: the connection ended abnormally.
        """
        if self._exhausted:
            return None
        try:
            item = await asyncio.wait_for(self._frames.get(), timeout)
        except (TimeoutError, asyncio.TimeoutError):
            raise TelarTimeoutError(f"no frame from session {self.session_id} within {timeout} s") from None
        if item is _END:
            self._exhausted = True
            return None
        if isinstance(item, BaseException):
            raise item
        frame: Frame = item
        return frame

    async def frames(self, timeout: float | None = None) -> AsyncIterator[Frame]:
        """Iterate over frames as they come, until the stream ends.

        ``timeout`` bounds the wait for each frame (``TelarTimeoutError``).
        """
        while True:
            frame = await self.next_frame(timeout)
            if frame is None:
                return
            yield frame

    def __aiter__(self) -> AsyncIterator[Frame]:
        return self.frames()

    async def next_event(self, *types: str, timeout: float | None = None) -> dict[str, Any]:
        """The next event message of one of ``types`` (any type if none given).

        Events are ``status``, ``applied``, ``pinned``, ``topology``, ``error``
        messages that answer nothing of this client's (``lagged``), and any
        type this client does not know. Events of other types met on the way
        are consumed.

        Raises:
            TelarTimeoutError: none within ``timeout`` seconds.
            StreamClosedError: the stream ended first.
        """
        loop = asyncio.get_running_loop()
        deadline = None if timeout is None else loop.time() + timeout
        while True:
            if self._events.empty() and self.closed:
                raise StreamClosedError(
                    f"the stream of {self.session_id} ended", close_code=self.close_code, close_reason=self.close_reason
                )
            left = None if deadline is None else max(0.0, deadline - loop.time())
            get = asyncio.ensure_future(self._events.get())
            closed = asyncio.ensure_future(self._closed.wait())
            done, _ = await asyncio.wait({get, closed}, timeout=left, return_when=asyncio.FIRST_COMPLETED)
            closed.cancel()
            if get not in done:
                get.cancel()
                if closed in done:
                    continue
                raise TelarTimeoutError(f"no {' or '.join(types) or 'event'} from {self.session_id} within {timeout} s")
            msg = get.result()
            if not types or msg.get("type") in types:
                return msg

    # -- writing ---------------------------------------------------------------

    async def _send(self, msg: Mapping[str, Any]) -> None:
        try:
            await self._ws.send(json.dumps(msg))
        except ConnectionClosed as e:
            raise StreamClosedError(
                f"the stream of {self.session_id} is closed", close_code=e.rcvd.code if e.rcvd else None
            ) from e

    async def subscribe(
        self,
        every: int | None = None,
        max_fps: float | None = None,
        fields: str | Iterable[str] | None = None,
        *,
        timeout: float | None = 10.0,
    ) -> Subscription:
        """Choose which frames and parts of them this client receives.

        What is left ``None`` keeps its current setting. ``fields`` is any of
        ``"positions"``, ``"strain_energy"``, ``"observables"`` (``[]``
        stops frames altogether).

        Returns:
            The whole subscription now in force (the ``subscribed`` answer).

        Raises:
            SubscribeError: the server refused it (``invalid_value``,
                ``invalid_body``; ``field`` names what).
        """
        msg = subscribe_message(every, max_fps, fields)
        async with self._sub_lock:
            fut: asyncio.Future[Subscription] = asyncio.get_running_loop().create_future()
            self._sub_future = fut
            try:
                await self._send(msg)
                return await asyncio.wait_for(fut, timeout)
            except (TimeoutError, asyncio.TimeoutError):
                raise TelarTimeoutError(f"no answer to subscribe within {timeout} s") from None
            finally:
                self._sub_future = None

    async def control(self, op: str, *, timeout: float | None = 15.0, **fields: Any) -> Ack:
        """Send a ``control`` message and wait for its ``ack``.

        ``fields`` are the operation's own (``i``, ``j``, ``target``,
        ``velocity``, ``viscosity``, ``gusts``).

        Raises:
            ControlError: the server answered with an ``error`` (``code``,
                ``field`` and ``id`` set).
        """
        msg_id = next(self._ids)
        fut: asyncio.Future[Ack] = asyncio.get_running_loop().create_future()
        self._pending[msg_id] = fut
        try:
            await self._send(control_message(op, msg_id, **fields))
            return await asyncio.wait_for(fut, timeout)
        except (TimeoutError, asyncio.TimeoutError):
            raise TelarTimeoutError(f"no answer to control {op!r} within {timeout} s") from None
        finally:
            self._pending.pop(msg_id, None)

    async def pause(self) -> Ack:
        """Stop stepping (status ``paused``)."""
        return await self.control("pause")

    async def resume(self) -> Ack:
        """Step again (status ``running``)."""
        return await self.control("resume")

    async def reset(self) -> Ack:
        """Start afresh from the spec (step 0)."""
        return await self.control("reset")

    async def set_wind(
        self, velocity: Sequence[float] | None = None, viscosity: float | None = None, gusts: bool | None = None
    ) -> Ack:
        """Change the fluid's velocity, viscosity, or whether the gusts move it."""
        return await self.control("wind", velocity=velocity, viscosity=viscosity, gusts=gusts)

    async def pin(self, i: int, j: int) -> Ack:
        """Hold particle ``(i, j)`` fixed where it is now."""
        return await self.control("pin", i=i, j=j)

    async def unpin(self, i: int, j: int) -> Ack:
        """Free particle ``(i, j)``."""
        return await self.control("unpin", i=i, j=j)

    async def drag(self, i: int, j: int, target: Sequence[float]) -> Ack:
        """Pull particle ``(i, j)`` toward ``target`` (m) until released."""
        return await self.control("drag", i=i, j=j, target=target)

    async def release(self, i: int, j: int) -> Ack:
        """Let go of a dragged particle."""
        return await self.control("release", i=i, j=j)


class StreamConnector:
    """An awaitable, ``async with``-able handle that opens a :class:`Stream`.

    ``await connector`` gives an open stream (close it yourself);
    ``async with connector as stream:`` closes it at the end of the block.
    When ``every``, ``max_fps`` or ``fields`` is given, the stream is
    subscribed so before it is handed over.
    """

    def __init__(
        self,
        url: str,
        *,
        headers: Mapping[str, str] | None = None,
        open_timeout: float | None = 10.0,
        queue_size: int = 256,
        on_event: EventCallback | None = None,
        every: int | None = None,
        max_fps: float | None = None,
        fields: str | Iterable[str] | None = None,
    ) -> None:
        self._url = url
        self._headers = dict(headers or {})
        self._open_timeout = open_timeout
        self._queue_size = queue_size
        self._on_event = on_event
        self._sub = (every, max_fps, fields)
        self._stream: Stream | None = None

    async def _open(self) -> Stream:
        stream = await Stream.open(
            self._url,
            headers=self._headers,
            open_timeout=self._open_timeout,
            queue_size=self._queue_size,
            on_event=self._on_event,
        )
        if any(x is not None for x in self._sub):
            try:
                await stream.subscribe(*self._sub, timeout=self._open_timeout)
            except BaseException:
                await stream.close()
                raise
        return stream

    def __await__(self) -> Generator[Any, None, Stream]:
        return self._open().__await__()

    async def __aenter__(self) -> Stream:
        self._stream = await self._open()
        return self._stream

    async def __aexit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._stream is not None:
            await self._stream.close()
            self._stream = None


class BlockingStream:
    """A :class:`Stream` driven from ordinary (non-asyncio) code.

    The stream lives on a private event loop in a daemon thread; each method
    runs the matching coroutine there and waits for it. Use it as a ``with``
    block, or call :meth:`close`. An ``on_event`` callback runs on that
    thread.
    """

    def __init__(
        self,
        url: str,
        *,
        headers: Mapping[str, str] | None = None,
        open_timeout: float | None = 10.0,
        queue_size: int = 256,
        on_event: EventCallback | None = None,
        every: int | None = None,
        max_fps: float | None = None,
        fields: str | Iterable[str] | None = None,
    ) -> None:
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="telar-stream", daemon=True)
        self._thread.start()
        connector = StreamConnector(
            url,
            headers=headers,
            open_timeout=open_timeout,
            queue_size=queue_size,
            on_event=on_event,
            every=every,
            max_fps=max_fps,
            fields=fields,
        )
        try:
            self._stream: Stream = self._run(connector._open())
        except BaseException:
            self._stop_loop()
            raise

    def _run(self, coro: Coroutine[Any, Any, _T]) -> _T:
        fut: concurrent.futures.Future[_T] = asyncio.run_coroutine_threadsafe(coro, self._loop)
        try:
            return fut.result()
        except BaseException:
            fut.cancel()
            raise

    def _stop_loop(self) -> None:
        if self._loop.is_closed():
            return
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=10)
        if not self._thread.is_alive():
            self._loop.close()

    @property
    def stream(self) -> Stream:
        """The underlying :class:`Stream` (its attributes are safe to read)."""
        return self._stream

    @property
    def hello(self) -> dict[str, Any]:
        """The server's ``hello`` message."""
        return self._stream.hello

    @property
    def particles(self) -> int:
        """The session's particle count."""
        return self._stream.particles

    @property
    def status(self) -> str:
        """The session's status, as the last ``status`` event gave it."""
        return self._stream.status

    @property
    def pinned(self) -> list[int]:
        """Flat indices of the pinned particles, as the last ``pinned`` event gave them."""
        return list(self._stream.pinned)

    @property
    def closed(self) -> bool:
        """Whether the connection has ended."""
        return self._stream.closed

    def close(self) -> None:
        """Close the connection and stop the private loop."""
        if self._loop.is_closed():
            return
        try:
            self._run(self._stream.close())
        finally:
            self._stop_loop()

    def __enter__(self) -> BlockingStream:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def next_frame(self, timeout: float | None = None) -> Frame | None:
        """The next frame, or ``None`` once the stream has ended (see :meth:`Stream.next_frame`)."""
        return self._run(self._stream.next_frame(timeout))

    def frames(self, timeout: float | None = None) -> Iterator[Frame]:
        """Iterate over frames until the stream ends; ``timeout`` bounds each wait."""
        while True:
            frame = self.next_frame(timeout)
            if frame is None:
                return
            yield frame

    def __iter__(self) -> Iterator[Frame]:
        return self.frames()

    def next_event(self, *types: str, timeout: float | None = None) -> dict[str, Any]:
        """The next event of one of ``types`` (see :meth:`Stream.next_event`)."""
        return self._run(self._stream.next_event(*types, timeout=timeout))

    def wait_closed(self, timeout: float | None = None) -> None:
        """Wait until the server closes the connection."""
        self._run(self._stream.wait_closed(timeout))

    def subscribe(
        self,
        every: int | None = None,
        max_fps: float | None = None,
        fields: str | Iterable[str] | None = None,
        *,
        timeout: float | None = 10.0,
    ) -> Subscription:
        """Change the subscription (see :meth:`Stream.subscribe`)."""
        return self._run(self._stream.subscribe(every, max_fps, fields, timeout=timeout))

    def control(self, op: str, *, timeout: float | None = 15.0, **fields: Any) -> Ack:
        """Send a ``control`` message and wait for its ``ack`` (see :meth:`Stream.control`)."""
        return self._run(self._stream.control(op, timeout=timeout, **fields))

    def pause(self) -> Ack:
        """Stop stepping."""
        return self.control("pause")

    def resume(self) -> Ack:
        """Step again."""
        return self.control("resume")

    def reset(self) -> Ack:
        """Start afresh from the spec."""
        return self.control("reset")

    def set_wind(
        self, velocity: Sequence[float] | None = None, viscosity: float | None = None, gusts: bool | None = None
    ) -> Ack:
        """Change the wind."""
        return self.control("wind", velocity=velocity, viscosity=viscosity, gusts=gusts)

    def pin(self, i: int, j: int) -> Ack:
        """Hold particle ``(i, j)`` fixed."""
        return self.control("pin", i=i, j=j)

    def unpin(self, i: int, j: int) -> Ack:
        """Free particle ``(i, j)``."""
        return self.control("unpin", i=i, j=j)

    def drag(self, i: int, j: int, target: Sequence[float]) -> Ack:
        """Pull particle ``(i, j)`` toward ``target``."""
        return self.control("drag", i=i, j=j, target=target)

    def release(self, i: int, j: int) -> Ack:
        """Let go of a dragged particle."""
        return self.control("release", i=i, j=j)
