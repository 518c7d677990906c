"""The exceptions the client raises.

Every exception derives from :class:`TelarError`. An HTTP answer with an
error status becomes an :class:`ApiError` (or one of its subclasses, chosen
by status), carrying the server's JSON error body
``{"error": {"code", "message", "field"}}`` as attributes. Errors that the
WebSocket stream reports, and problems with the stream itself, derive from
:class:`StreamError`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

__all__ = [
    "TelarError",
    "TelarConnectionError",
    "TelarTimeoutError",
    "ApiError",
    "BadRequestError",
    "UnauthorizedError",
    "ForbiddenError",
    "NotFoundError",
    "ConflictError",
    "ValidationError",
    "RateLimitError",
    "ServiceUnavailableError",
    "ServerError",
    "StreamError",
    "RealtimeWarning",
    "ControlError",
    "SubscribeError",
    "FrameFormatError",
    "ProtocolError",
    "StreamClosedError",
    "StudyFailedError",
    "error_from_status",
]


class TelarError(Exception):
    """Base class of every error raised by ``telar_client``."""


class TelarConnectionError(TelarError, ConnectionError):
    """The server could not be reached (refused, reset, DNS, TLS...)."""


class TelarTimeoutError(TelarError, TimeoutError):
    """A request, a wait or a stream read took longer than allowed."""


class ApiError(TelarError):
    """The server answered with an error status.

    Attributes:
        status: the HTTP status code (404, 422, ...).
        code: the server's stable error code (``not_found``,
            ``invalid_spec``, ...); ``None`` if the body had none.
        message: the server's explanation, for people.
        field: the offending field's path (``spec.grid.nx``, ``i``, ``id``),
            when the server names one; else ``None``.
        method: the request's method.
        url: the request's URL.
        headers: the response headers.
        body: the decoded JSON body, or the raw text if it was not JSON.
    """

    def __init__(
        self,
        status: int,
        code: str | None,
        message: str,
        field: str | None = None,
        *,
        method: str | None = None,
        url: str | None = None,
        headers: Mapping[str, str] | None = None,
        body: Any = None,
    ) -> None:
        self.status = status
        self.code = code
        self.message = message
        self.field = field
        self.method = method
        self.url = url
        self.headers: dict[str, str] = dict(headers or {})
        self.body = body
        super().__init__(self._describe())

    def _describe(self) -> str:
        where = f" {self.method} {self.url}" if self.method and self.url else ""
        field = f" [{self.field}]" if self.field else ""
        return f"{self.status} {self.code or 'error'}{field}: {self.message}{where}"


class BadRequestError(ApiError):
    """400: malformed JSON, a bad path segment, not a WebSocket upgrade..."""


class UnauthorizedError(ApiError):
    """401: no token, or a token the server does not accept."""


class ForbiddenError(ApiError):
    """403: a host or origin the server refuses."""


class NotFoundError(ApiError):
    """404: no such session, study, run, file or route."""


class ConflictError(ApiError):
    """409: the session has ended, a file is not ready, no checkpoint..."""


class ValidationError(ApiError):
    """422: a body of the wrong shape, a spec that breaks a rule, a value out of range."""


class RateLimitError(ApiError):
    """429: a server limit, a token quota, or the rate limit.

    Attributes:
        retry_after: seconds the server asks to wait (``Retry-After``), if given.
    """

    @property
    def retry_after(self) -> float | None:
        value = self.headers.get("retry-after")
        try:
            return float(value) if value is not None else None
        except ValueError:
            return None


class ServiceUnavailableError(ApiError):
    """503: the session did not answer, the catalogue failed, or the server is shutting down."""


class ServerError(ApiError):
    """Any other 5xx answer."""


_BY_STATUS: dict[int, type[ApiError]] = {
    400: BadRequestError,
    401: UnauthorizedError,
    403: ForbiddenError,
    404: NotFoundError,
    409: ConflictError,
    422: ValidationError,
    429: RateLimitError,
    503: ServiceUnavailableError,
}


def error_from_status(
    status: int,
    content: bytes | str | None,
    *,
    method: str | None = None,
    url: str | None = None,
    headers: Mapping[str, str] | None = None,
) -> ApiError:
    """Build the :class:`ApiError` subclass for an error answer.

    ``content`` is the response body; the server's JSON error shape is parsed
    when present, and any other body is kept as the message.
    """
    text = content.decode("utf-8", "replace") if isinstance(content, bytes) else (content or "")
    body: Any = text
    code: str | None = None
    field: str | None = None
    message = text.strip() or f"HTTP {status}"
    try:
        body = json.loads(text) if text else None
    except ValueError:
        body = text
    if isinstance(body, dict) and isinstance(body.get("error"), dict):
        err = body["error"]
        code = err.get("code") if isinstance(err.get("code"), str) else None
        if isinstance(err.get("message"), str):
            message = err["message"]
        field = err.get("field") if isinstance(err.get("field"), str) else None
    cls = _BY_STATUS.get(status)
    if cls is None:
        cls = ServerError if status >= 500 else ApiError
    lowered = {k.lower(): v for k, v in (headers or {}).items()}
    return cls(status, code, message, field, method=method, url=url, headers=lowered, body=body)


class StreamError(TelarError):
    """A problem on a session's WebSocket stream.

    Attributes:
        code: the server's error code, when the server reported one.
        field: the offending field, when the server named one.
        id: the ``id`` of the ``control`` message the error answers, if any.
    """

    def __init__(
        self,
        message: str,
        *,
        code: str | None = None,
        field: str | None = None,
        id: Any = None,
    ) -> None:
        self.code = code
        self.message = message
        self.field = field
        self.id = id
        head = f"{code}" + (f" [{field}]" if field else "") + ": " if code else ""
        super().__init__(f"{head}{message}")

    @classmethod
    def from_message(cls, msg: Mapping[str, Any]) -> StreamError:
        """Build the error from a stream ``error`` message."""
        return cls(
            str(msg.get("message", "")),
            code=msg.get("code"),
            field=msg.get("field"),
            id=msg.get("id"),
        )


class ControlError(StreamError):
    """The server refused a ``control`` message sent over the stream."""


class SubscribeError(StreamError):
    """The server refused a ``subscribe`` message."""


class FrameFormatError(StreamError):
    """A binary frame does not follow the layout of ``api/stream.md``."""


class ProtocolError(StreamError):
    """The server speaks a stream protocol this client does not know."""


class StreamClosedError(StreamError):
    """The stream closed, abnormally or while an answer was awaited.

    Attributes:
        close_code: the WebSocket close code (1000, 1006, ...), if known.
        close_reason: the close reason the server gave, if any.
    """

    def __init__(self, message: str, *, close_code: int | None = None, close_reason: str | None = None) -> None:
        self.close_code = close_code
        self.close_reason = close_reason
        super().__init__(message)


class StudyFailedError(TelarError):
    """A study ended ``failed`` or ``cancelled`` while it was awaited.

    Attributes:
        study_id: the study's id.
        status: ``failed`` or ``cancelled``.
        error: the server's explanation for a failed study, if any.
    """

    def __init__(self, study_id: str, status: str, error: str | None) -> None:
        self.study_id = study_id
        self.status = status
        self.error = error
        tail = f": {error}" if error else ""
        super().__init__(f"study {study_id} ended {status}{tail}")


class RealtimeWarning(UserWarning):
    """A realtime session the server expects not to keep up with its speed.

    Issued (with :func:`warnings.warn`) by :meth:`Client.create_session` for
    each of the server's ``warnings``; the figures are in the session's
    :attr:`Session.realtime_estimate`. Pass ``strict_realtime=True`` to have
    such a session refused instead (a :class:`ValidationError` with code
    ``cannot_keep_up``).
    """
