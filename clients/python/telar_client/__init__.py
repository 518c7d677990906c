"""Python client of telar, the cloth-simulation server.

A minimal session::

    from telar_client import Client

    with Client("http://127.0.0.1:8080") as client:
        session = client.create_session("examples/two-corners.json", fps=30)
        for frame in session.iter_frames(fields=["positions", "observables"]):
            print(frame.step, frame.positions.shape, frame.observables["kinetic"])
            if frame.step > 10_000:
                break
        session.delete()
"""

from __future__ import annotations

from .client import BUILTIN_STUDIES, DEFAULT_URL, Client
from .codec import decode_frame, encode_frame
from .errors import (
    ApiError,
    BadRequestError,
    ConflictError,
    ControlError,
    ForbiddenError,
    FrameFormatError,
    NotFoundError,
    ProtocolError,
    RateLimitError,
    RealtimeWarning,
    ServerError,
    ServiceUnavailableError,
    StreamClosedError,
    StreamError,
    StudyFailedError,
    SubscribeError,
    TelarConnectionError,
    TelarError,
    TelarTimeoutError,
    UnauthorizedError,
    ValidationError,
)
from .frame import Frame
from .models import Ack, Finding, Progress, Subscription
from .runs import Run, RunPage
from .session import Session
from .stream import BlockingStream, Stream, StreamConnector
from .study import Study

__version__ = "0.1.0"

__all__ = [
    "__version__",
    "Client",
    "DEFAULT_URL",
    "BUILTIN_STUDIES",
    "Session",
    "Study",
    "Run",
    "RunPage",
    "Stream",
    "StreamConnector",
    "BlockingStream",
    "Frame",
    "Ack",
    "Finding",
    "Progress",
    "Subscription",
    "decode_frame",
    "encode_frame",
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
    "ControlError",
    "SubscribeError",
    "FrameFormatError",
    "ProtocolError",
    "StreamClosedError",
    "StudyFailedError",
]
