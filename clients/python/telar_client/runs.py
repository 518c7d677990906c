"""The run catalogue (``/api/v1/runs``): every session and study, live or ended."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ._util import segment

if TYPE_CHECKING:
    from .client import Client

__all__ = ["Run", "RunPage"]


class Run:
    """One row of the run catalogue: a session or a study, kept across restarts.

    ``data`` is the server's ``Run`` object; ``spec`` is only in
    :meth:`Client.run`'s answer (call :meth:`refresh` for it).
    """

    def __init__(self, client: Client, data: Mapping[str, Any]) -> None:
        self._client = client
        self.data: dict[str, Any] = dict(data)
        self.id: str = str(data["id"])

    def __repr__(self) -> str:
        return f"Run({self.id!r}, kind={self.kind!r}, status={self.status!r})"

    @property
    def path(self) -> str:
        """The run's REST path, ``/api/v1/runs/{id}``."""
        return f"/api/v1/runs/{segment(self.id)}"

    @property
    def kind(self) -> str:
        """``session`` or ``study``."""
        return str(self.data.get("kind", ""))

    @property
    def status(self) -> str:
        """The run's status (a session's or a study's, or ``interrupted``)."""
        return str(self.data.get("status", ""))

    @property
    def mode(self) -> str | None:
        """A session's mode; ``None`` for a study."""
        mode = self.data.get("mode")
        return str(mode) if mode is not None else None

    @property
    def name(self) -> str:
        """A study's name; empty for a session."""
        return str(self.data.get("name", ""))

    @property
    def created(self) -> str:
        """When it was created, RFC 3339 UTC."""
        return str(self.data.get("created", ""))

    @property
    def ended(self) -> str | None:
        """When it ended, RFC 3339 UTC, or ``None`` while live."""
        ended = self.data.get("ended")
        return str(ended) if ended is not None else None

    @property
    def files(self) -> dict[str, str]:
        """Each file's name and the URL that downloads it."""
        return dict(self.data.get("files", {}))

    @property
    def observables(self) -> dict[str, Any]:
        """A session's last observables; a study's runs, diverged, wall time and findings."""
        return dict(self.data.get("observables") or {})

    @property
    def spec(self) -> dict[str, Any] | None:
        """The cloth spec of a session, the study spec of a study (after :meth:`refresh`)."""
        spec = self.data.get("spec")
        return dict(spec) if isinstance(spec, Mapping) else None

    def refresh(self) -> Run:
        """Fetch the run again, with its spec."""
        self.data = dict(self._client.request_json("GET", self.path))
        return self

    def file(self, name: str) -> bytes:
        """The content of one of the run's files."""
        return self._client.get_bytes(f"{self.path}/files/{segment(name)}")

    def download(self, name: str, path: str | os.PathLike[str] | None = None) -> Path:
        """Save one of the run's files to ``path`` (a file, a folder, or ``None`` for ``./name``)."""
        return self._client.download(f"{self.path}/files/{segment(name)}", path, name=name)

    def download_cache(self, name: str, path: str | os.PathLike[str] | None = None) -> Path:
        """Save a finished run's mesh cache.

        ``name`` is ``cloth.usda``, ``cloth.glb``, ``rest.obj``, ``last.obj`` or ``frame-N.obj``.
        """
        return self._client.download(f"{self.path}/cache/{segment(name)}", path, name=name)


@dataclass
class RunPage:
    """One page of :meth:`Client.runs`.

    Attributes:
        runs: the page's runs, newest first.
        next_cursor: the ``cursor`` of the next page, or ``None`` on the last.
    """

    runs: list[Run] = field(default_factory=list)
    next_cursor: str | None = None
