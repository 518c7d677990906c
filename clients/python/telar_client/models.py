"""Small value types shared by the REST and stream sides of the client."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["Ack", "Subscription", "Finding", "Progress"]


@dataclass(frozen=True)
class Ack:
    """The answer to a control operation, once it has taken effect.

    Attributes:
        op: the operation (``pause``, ``resume``, ``reset``, ``wind``,
            ``pin``, ``unpin``, ``drag``, ``release``).
        step: the step before which it took effect (0 after a reset).
        status: the session's status after it (``running``, ``paused``, ...).
        id: the ``id`` of the stream ``control`` message it answers; ``None``
            for REST answers.
    """

    op: str
    step: int
    status: str
    id: Any = None

    @classmethod
    def from_json(cls, body: Mapping[str, Any]) -> Ack:
        """Build from a REST ``Ack`` body or a stream ``ack`` message."""
        return cls(op=str(body["op"]), step=int(body["step"]), status=str(body["status"]), id=body.get("id"))


@dataclass(frozen=True)
class Subscription:
    """The subscription in force on a stream (the ``subscribed`` message).

    Attributes:
        every: only every n-th published frame is sent.
        max_fps: the rate limit, frames per second, or ``None`` for none.
        fields: which of ``positions``, ``strain_energy``, ``observables``
            are sent.
    """

    every: int = 1
    max_fps: float | None = None
    fields: tuple[str, ...] = ("positions", "strain_energy", "observables")

    @classmethod
    def from_json(cls, msg: Mapping[str, Any]) -> Subscription:
        """Build from a ``subscribed`` message."""
        max_fps = msg.get("max_fps")
        return cls(
            every=int(msg.get("every", 1)),
            max_fps=float(max_fps) if max_fps is not None else None,
            fields=tuple(msg.get("fields", ())),
        )


@dataclass(frozen=True)
class Finding:
    """One of a built-in study's checked claims.

    Attributes:
        claim: the report's claim.
        measured: what the study measured, with numbers (Markdown).
        holds: the verdict.
    """

    claim: str
    measured: str
    holds: bool

    @classmethod
    def from_json(cls, body: Mapping[str, Any]) -> Finding:
        """Build from one entry of a study's ``findings``."""
        return cls(claim=str(body["claim"]), measured=str(body["measured"]), holds=bool(body["holds"]))


@dataclass(frozen=True)
class Progress:
    """A study's progress as its view gives it.

    Attributes:
        fraction: steps done over all steps, 0 to 1.
        runs_done: runs completed.
        runs_total: runs in the study.
        status: the study's status at that moment.
    """

    fraction: float
    runs_done: int
    runs_total: int
    status: str

    @classmethod
    def from_view(cls, view: Mapping[str, Any]) -> Progress:
        """Build from a ``StudyView``."""
        p = view.get("progress") or {}
        return cls(
            fraction=float(p.get("fraction", 0.0)),
            runs_done=int(p.get("runs_done", 0)),
            runs_total=int(p.get("runs_total", 0)),
            status=str(view.get("status", "")),
        )
