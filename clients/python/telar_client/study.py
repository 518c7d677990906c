"""A :class:`Study` of the server: a sweep of batch runs, and its results."""

from __future__ import annotations

import json
import os
import time as _time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ._util import segment
from .errors import StudyFailedError, TelarTimeoutError
from .models import Finding, Progress

if TYPE_CHECKING:
    from .client import Client

__all__ = ["Study", "ProgressCallback"]

ProgressCallback = Callable[[Progress], None]
"""Called by :meth:`Study.wait` whenever the progress changes."""


class Study:
    """One study: a built-in of the report, or a sweep from a study spec.

    Get one from :meth:`Client.start_study`, :meth:`Client.study` or
    :meth:`Client.studies`. ``view`` is the server's ``StudyView`` as last
    fetched.
    """

    def __init__(self, client: Client, view: Mapping[str, Any]) -> None:
        self._client = client
        self.view: dict[str, Any] = dict(view)
        self.id: str = str(view["id"])

    def __repr__(self) -> str:
        return f"Study({self.id!r}, name={self.view.get('name')!r}, status={self.view.get('status')!r})"

    @property
    def path(self) -> str:
        """The study's REST path, ``/api/v1/studies/{id}``."""
        return f"/api/v1/studies/{segment(self.id)}"

    @property
    def name(self) -> str:
        """The study's name (its spec's ``name``)."""
        return str(self.view.get("name", ""))

    @property
    def title(self) -> str:
        """One line on what the study asks."""
        return str(self.view.get("title", ""))

    @property
    def status(self) -> str:
        """``running``, ``done``, ``failed`` or ``cancelled`` (cached)."""
        return str(self.view["status"])

    @property
    def placement(self) -> str:
        """``local`` (this server's threads) or ``cluster`` (a Kubernetes Job)."""
        return str(self.view.get("placement", "local"))

    @property
    def cluster(self) -> dict[str, Any] | None:
        """Its Job (``job``, ``namespace``, ``slices``) when placed on the cluster."""
        job = self.view.get("cluster")
        return dict(job) if isinstance(job, Mapping) else None

    @property
    def progress(self) -> Progress:
        """The progress as last fetched."""
        return Progress.from_view(self.view)

    def info(self) -> dict[str, Any]:
        """Fetch the study's view, cache it and return it."""
        self.view = dict(self._client.request_json("GET", self.path))
        return self.view

    def refresh(self) -> Study:
        """Fetch the view again and return this study."""
        self.info()
        return self

    def wait(
        self,
        progress: ProgressCallback | None = None,
        timeout: float | None = None,
        *,
        interval: float = 0.2,
    ) -> Study:
        """Poll until the study is ``done``; return it.

        Args:
            progress: called with a :class:`Progress` at the first poll and
                whenever the progress or status changes.
            timeout: seconds to wait at most.
            interval: seconds between polls.

        Raises:
            StudyFailedError: the study ended ``failed`` or ``cancelled``.
            TelarTimeoutError: it was still running after ``timeout`` seconds.
        """
        deadline = None if timeout is None else _time.monotonic() + timeout
        last: Progress | None = None
        while True:
            view = self.info()
            now = Progress.from_view(view)
            if progress is not None and now != last:
                progress(now)
            last = now
            status = view["status"]
            if status == "done":
                return self
            if status in ("failed", "cancelled"):
                raise StudyFailedError(self.id, status, view.get("error"))
            if deadline is not None and _time.monotonic() >= deadline:
                raise TelarTimeoutError(
                    f"study {self.id} still {status} after {timeout} s ({now.runs_done}/{now.runs_total} runs)"
                )
            _time.sleep(interval)

    def findings(self) -> list[Finding]:
        """The built-in's checked findings (empty for a sweep of one's own, or before it is done)."""
        if self.view.get("status") == "running":
            self.info()
        return [Finding.from_json(f) for f in self.view.get("findings", [])]

    def files(self) -> dict[str, str]:
        """Each file's name and its download path (once done)."""
        if "files" not in self.view:
            self.info()
        return dict(self.view.get("files", {}))

    def summary(self) -> dict[str, Any]:
        """The study's ``summary.json``, parsed."""
        value: dict[str, Any] = json.loads(self.file("summary.json"))
        return value

    def file(self, name: str) -> bytes:
        """The content of one of the study's files."""
        return self._client.get_bytes(f"{self.path}/files/{segment(name)}")

    def download(self, name: str, path: str | os.PathLike[str] | None = None) -> Path:
        """Save one of the study's files to ``path`` (a file, a folder, or ``None`` for ``./name``)."""
        return self._client.download(f"{self.path}/files/{segment(name)}", path, name=name)

    def delete(self) -> dict[str, Any]:
        """Cancel a running study, or remove an ended one with its folder; the view as of then."""
        self.view = dict(self._client.request_json("DELETE", self.path))
        return self.view

    cancel = delete
