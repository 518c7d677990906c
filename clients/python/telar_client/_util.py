"""Helpers shared by the client's modules (not part of the public API)."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any
from urllib.parse import quote

__all__ = ["load_json", "segment", "drop_none", "destination"]


def load_json(source: Mapping[str, Any] | str | os.PathLike[str]) -> dict[str, Any]:
    """A JSON object given as a mapping, or read from a file path."""
    if isinstance(source, Mapping):
        return dict(source)
    path = Path(source)
    with path.open("r", encoding="utf-8") as f:
        value = json.load(f)
    if not isinstance(value, dict):
        raise ValueError(f"{path} holds a JSON {type(value).__name__}, expected an object")
    return value


def segment(value: object) -> str:
    """One URL path segment, percent-encoded."""
    return quote(str(value), safe="")


def drop_none(**fields: Any) -> dict[str, Any]:
    """The keyword arguments that are not ``None``."""
    return {k: v for k, v in fields.items() if v is not None}


def destination(name: str, path: str | os.PathLike[str] | None) -> Path:
    """Where a download named ``name`` goes: ``path``, inside ``path`` if it is a folder, or ``./name``."""
    if path is None:
        return Path.cwd() / name
    p = Path(path)
    return p / name if p.is_dir() else p
