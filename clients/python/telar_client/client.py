"""The :class:`Client`: the server's REST API over HTTP."""

from __future__ import annotations

import os
import ssl
import warnings
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any
from urllib.parse import urljoin, urlsplit, urlunsplit

import httpx

from ._util import destination, drop_none, load_json, segment
from .errors import RealtimeWarning, TelarConnectionError, TelarTimeoutError, error_from_status
from .runs import Run, RunPage
from .session import Session
from .study import Study

__all__ = ["Client", "DEFAULT_URL", "BUILTIN_STUDIES"]

DEFAULT_URL = "http://127.0.0.1:8080"
"""``telar serve``'s default address."""

BUILTIN_STUDIES = ("separation-vs-k", "damping-vs-kinetic-energy", "forces-over-time", "rest-time-vs-support")
"""The names of the server's built-in studies."""

_MAX_REDIRECTS = 5


class Client:
    """A connection to a telar server.

    Args:
        url: the server's base URL, e.g. ``http://127.0.0.1:8080``.
        token: an API token (``telar token create``, or the admin token) for a
            server run with ``--auth tokens``; sent as ``Authorization: Bearer``
            on every request and on the stream's upgrade.
        timeout: seconds each HTTP request may take (connect, read, write).
        stream_open_timeout: seconds a stream may take to open and say hello.
        verify: TLS verification, as ``httpx`` takes it (``True``, ``False``,
            an ``ssl.SSLContext``, or a CA bundle path).
        transport: an ``httpx`` transport, for tests.

    Use it as a context manager, or call :meth:`close`. A ``307 elsewhere``
    answer (a session on another replica) is followed with the same method,
    body and token; any other answer of 300 or more raises an
    :class:`~telar_client.errors.ApiError`.
    """

    def __init__(
        self,
        url: str = DEFAULT_URL,
        token: str | None = None,
        timeout: float | None = 30.0,
        *,
        stream_open_timeout: float | None = 10.0,
        verify: bool | str | ssl.SSLContext = True,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        self.url = url.rstrip("/")
        self.token = token
        self.timeout = timeout
        self.stream_open_timeout = stream_open_timeout
        headers = {"User-Agent": "telar-client-python"}
        if token:
            headers["Authorization"] = f"Bearer {token}"
        self._http = httpx.Client(
            base_url=self.url,
            timeout=timeout,
            headers=headers,
            follow_redirects=False,
            verify=verify,
            transport=transport,
        )

    # -- plumbing ------------------------------------------------------------

    def close(self) -> None:
        """Close the HTTP connection pool."""
        self._http.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Client({self.url!r}{', token=...' if self.token else ''})"

    @property
    def stream_headers(self) -> dict[str, str]:
        """The headers a stream upgrade carries (the token, if any)."""
        return {"Authorization": f"Bearer {self.token}"} if self.token else {}

    def ws_url(self, path_or_url: str) -> str:
        """The ``ws://`` (or ``wss://``) URL of a server path, or of an absolute ``http(s)``/``ws(s)`` URL."""
        full = path_or_url if "://" in path_or_url else self.url + path_or_url
        parts = urlsplit(full)
        scheme = {"http": "ws", "https": "wss"}.get(parts.scheme, parts.scheme)
        return urlunsplit((scheme, parts.netloc, parts.path, parts.query, parts.fragment))

    def _send(
        self,
        method: str,
        path: str,
        *,
        json: Any = None,
        params: Mapping[str, Any] | None = None,
        stream: bool = False,
    ) -> httpx.Response:
        url: str = path
        for _ in range(_MAX_REDIRECTS + 1):
            request = self._http.build_request(method, url, json=json, params=params)
            try:
                response = self._http.send(request, stream=stream)
            except httpx.TimeoutException as e:
                raise TelarTimeoutError(f"{method} {request.url} took longer than {self.timeout} s") from e
            except httpx.TransportError as e:
                raise TelarConnectionError(f"{method} {request.url}: {e}") from e
            if response.status_code in (307, 308) and "location" in response.headers:
                response.close()
                url = urljoin(str(request.url), response.headers["location"])
                params = None  # the Location carries the query
                continue
            if response.status_code >= 300:
                content = response.read() if stream else response.content
                response.close()
                raise error_from_status(
                    response.status_code, content, method=method, url=str(request.url), headers=response.headers
                )
            return response
        raise TelarConnectionError(f"{method} {path}: more than {_MAX_REDIRECTS} redirects")

    def request(
        self, method: str, path: str, *, json: Any = None, params: Mapping[str, Any] | None = None
    ) -> httpx.Response:
        """Send one request to a server path (``/api/v1/...``) and return its successful response.

        Raises:
            ApiError: (or a subclass) for any status of 300 and above (but a
                followed 307), with the
                server's ``code``, ``message`` and ``field``.
            TelarConnectionError: the server could not be reached.
            TelarTimeoutError: it took longer than ``timeout``.
        """
        return self._send(method, path, json=json, params=params)

    def request_json(self, method: str, path: str, *, json: Any = None, params: Mapping[str, Any] | None = None) -> Any:
        """:meth:`request`, and the response's JSON body."""
        return self._send(method, path, json=json, params=params).json()

    def get_bytes(self, path: str) -> bytes:
        """The whole body of ``GET path`` (a file download)."""
        return self._send("GET", path).content

    def download(self, path: str, dest: str | os.PathLike[str] | None = None, *, name: str | None = None) -> Path:
        """Stream ``GET path`` into a file and return the file's path.

        ``dest`` may be a file path, an existing folder (the file is named
        ``name``, or the last segment of ``path``), or ``None`` for the
        current folder.
        """
        target = destination(name or path.rstrip("/").rsplit("/", 1)[-1], dest)
        response = self._send("GET", path, stream=True)
        try:
            with target.open("wb") as f:
                for chunk in response.iter_bytes():
                    f.write(chunk)
        finally:
            response.close()
        return target

    # -- health ----------------------------------------------------------------

    def health(self) -> dict[str, Any]:
        """``GET /healthz``: ``{"status": "ok"}`` while the server is alive."""
        result: dict[str, Any] = self.request_json("GET", "/healthz")
        return result

    def ready(self) -> dict[str, Any]:
        """``GET /readyz``: ``{"status": "ready"}``; raises ``ServiceUnavailableError`` while shutting down."""
        result: dict[str, Any] = self.request_json("GET", "/readyz")
        return result

    def replica(self) -> dict[str, Any]:
        """``GET /api/v1/replica``: this replica's name, URL, counts and readiness."""
        result: dict[str, Any] = self.request_json("GET", "/api/v1/replica")
        return result

    def metrics(self) -> str:
        """``GET /metrics``: the Prometheus text."""
        return self.request("GET", "/metrics").text

    # -- sessions ----------------------------------------------------------------

    def create_session(
        self,
        spec: Mapping[str, Any] | str | os.PathLike[str],
        *,
        mode: str | None = None,
        speed: float | None = None,
        fps: float | None = None,
        record: bool | None = None,
        threads: int | None = None,
        strict_realtime: bool | None = None,
    ) -> Session:
        """Create a session from a cloth spec (a mapping, or a path to a JSON file).

        ``mode`` is ``realtime`` (the server's default) or ``batch``; options
        left ``None`` take the server's defaults. A realtime session the
        server measures as unable to keep up issues a :class:`RealtimeWarning`
        (its figures in :attr:`Session.realtime_estimate`), or with
        ``strict_realtime=True`` is refused with a :class:`ValidationError`
        (code ``cannot_keep_up``).
        """
        body = drop_none(
            spec=load_json(spec),
            mode=mode,
            speed=speed,
            fps=fps,
            record=record,
            threads=threads,
            strict_realtime=strict_realtime,
        )
        session = Session(self, self.request_json("POST", "/api/v1/sessions", json=body))
        for text in session.warnings:
            warnings.warn(RealtimeWarning(f"session {session.id}: {text}"), stacklevel=2)
        return session

    def replay(self, session_id: str, *, mode: str | None = None, threads: int | None = None) -> Session:
        """Run session ``session_id`` again from its log (``{"replay": id}``), as a new session."""
        body = drop_none(replay=session_id, mode=mode, threads=threads)
        return Session(self, self.request_json("POST", "/api/v1/sessions", json=body))

    def session(self, session_id: str) -> Session:
        """The session ``session_id`` (fetched, so an unknown id raises ``NotFoundError``)."""
        return Session(self, self.request_json("GET", f"/api/v1/sessions/{segment(session_id)}"))

    def sessions(self) -> list[Session]:
        """Every session the server holds, oldest first."""
        body = self.request_json("GET", "/api/v1/sessions")
        return [Session(self, view) for view in body["sessions"]]

    def equilibrium(
        self,
        spec: Mapping[str, Any] | str | os.PathLike[str],
        *,
        tolerance: float | None = None,
        max_iterations: int | None = None,
    ) -> dict[str, Any]:
        """The rest shape of a cloth spec (``POST /api/v1/equilibrium``), as the server reports it."""
        body = drop_none(spec=load_json(spec), tolerance=tolerance, max_iterations=max_iterations)
        result: dict[str, Any] = self.request_json("POST", "/api/v1/equilibrium", json=body)
        return result

    # -- studies -----------------------------------------------------------------

    def start_study(
        self,
        spec_or_name: Mapping[str, Any] | str | os.PathLike[str],
        *,
        quick: bool | None = None,
        placement: str | None = None,
        slices: int | None = None,
    ) -> Study:
        """Start a study: a built-in by name (``"forces-over-time"``), or a study spec.

        A study spec is a mapping, or a path to a JSON file (a ``str`` naming
        an existing file or ending in ``.json``, or a ``PathLike``). ``quick``
        asks for a built-in's shortened version. ``placement="cluster"`` runs
        it as a Kubernetes Job in ``slices`` pods, on a server started for a
        cluster (else the server refuses it: ``ValidationError``, field
        ``placement``).
        """
        extra = drop_none(quick=quick, placement=placement, slices=slices)
        if isinstance(spec_or_name, str) and not (spec_or_name.endswith(".json") or os.path.isfile(spec_or_name)):
            body: dict[str, Any] = {"builtin": spec_or_name, **extra}
        else:
            body = {"spec": load_json(spec_or_name), **extra}
        return Study(self, self.request_json("POST", "/api/v1/studies", json=body))

    def study(self, study_id: str) -> Study:
        """The study ``study_id`` (fetched)."""
        return Study(self, self.request_json("GET", f"/api/v1/studies/{segment(study_id)}"))

    def studies(self) -> list[Study]:
        """Every study the server keeps, oldest first."""
        body = self.request_json("GET", "/api/v1/studies")
        return [Study(self, view) for view in body["studies"]]

    # -- the run catalogue ---------------------------------------------------------

    def runs(
        self,
        *,
        status: str | None = None,
        kind: str | None = None,
        mode: str | None = None,
        since: str | None = None,
        limit: int | None = None,
        cursor: str | None = None,
    ) -> RunPage:
        """One page of the run catalogue, newest first (``GET /api/v1/runs``)."""
        params = drop_none(status=status, kind=kind, mode=mode, since=since, limit=limit, cursor=cursor)
        body = self.request_json("GET", "/api/v1/runs", params=params)
        return RunPage(runs=[Run(self, r) for r in body["runs"]], next_cursor=body.get("next_cursor"))

    def iter_runs(
        self,
        *,
        status: str | None = None,
        kind: str | None = None,
        mode: str | None = None,
        since: str | None = None,
        page_size: int | None = None,
    ) -> Iterator[Run]:
        """Every run of the catalogue that passes the filters, newest first, page after page."""
        cursor: str | None = None
        while True:
            page = self.runs(status=status, kind=kind, mode=mode, since=since, limit=page_size, cursor=cursor)
            yield from page.runs
            if not page.next_cursor:
                return
            cursor = page.next_cursor

    def run(self, run_id: str) -> Run:
        """One run of the catalogue, with its spec (``GET /api/v1/runs/{id}``)."""
        return Run(self, self.request_json("GET", f"/api/v1/runs/{segment(run_id)}"))
