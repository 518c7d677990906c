"""Helpers shared by the tests."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import pytest

__all__ = ["small_spec", "wait_until"]


def small_spec(nx: int = 8, ny: int = 8, **overrides: Any) -> dict[str, Any]:
    """A small vertical cloth hanging from its two top corners, quick to step."""
    spec: dict[str, Any] = {
        "version": 1,
        "grid": {"nx": nx, "ny": ny, "spacing": 0.1, "orientation": "vertical"},
        "springs": {"topology": 8, "stiffness": 10000},
        "damping": 0.5,
        "pins": {"preset": "top_corners"},
        "integrator": {"method": "beeman", "dt": 1e-4},
        "run": {"duration": 0.2, "record_interval": 0.01},
        "seed": 1,
    }
    spec.update(overrides)
    return spec


def wait_until(predicate: Callable[[], Any], timeout: float = 5.0, interval: float = 0.02) -> Any:
    """Poll ``predicate`` until it returns something true; fail after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"condition not met within {timeout} s")
        time.sleep(interval)
