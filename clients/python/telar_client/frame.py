"""The :class:`Frame` dataclass: one published frame of a session."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["Frame"]


@dataclass(frozen=True)
class Frame:
    """One frame of a session, from the stream or from ``GET .../frame``.

    Attributes:
        step: the time step index of the frame.
        time: simulated time, s.
        particles: the session's particle count ``n``.
        positions: ``(n, 3)`` float32 array of ``x, y, z`` per particle, m, in
            flat index order (``j * nx + i``); ``None`` when not subscribed.
        strain_energy: ``(n,)`` float32 array, each particle's share of the
            elastic energy, J; ``None`` when not subscribed.
        observables: the frame's scalar observables (``kinetic``,
            ``elastic``, ``force_net``, ...) as the server sent them, without
            the message's ``type``; ``None`` when not subscribed.
        state_hash: the 16-hex-digit hash of the frame's state, when known.
    """

    step: int
    time: float
    particles: int
    positions: npt.NDArray[np.float32] | None = field(default=None, repr=False)
    strain_energy: npt.NDArray[np.float32] | None = field(default=None, repr=False)
    observables: dict[str, Any] | None = field(default=None, repr=False)
    state_hash: str | None = None

    def observable(self, name: str) -> Any:
        """One observable by name (``"kinetic"``, ``"wind_velocity"``, ...).

        Raises:
            KeyError: the frame carries no observables, or none of that name.
        """
        if self.observables is None:
            raise KeyError(f"frame at step {self.step} carries no observables")
        return self.observables[name]

    def with_observables(self, observables: Mapping[str, Any]) -> Frame:
        """A copy of this frame with its ``observables`` message attached."""
        obs = {k: v for k, v in observables.items() if k != "type"}
        state_hash = obs.get("state_hash") if isinstance(obs.get("state_hash"), str) else self.state_hash
        return Frame(
            step=self.step,
            time=self.time,
            particles=self.particles,
            positions=self.positions,
            strain_energy=self.strain_energy,
            observables=obs,
            state_hash=state_hash,
        )

    @classmethod
    def from_observables(cls, observables: Mapping[str, Any], particles: int) -> Frame:
        """A frame made of an ``observables`` message alone (no binary arrays)."""
        return cls(
            step=int(observables["step"]),
            time=float(observables["time"]),
            particles=particles,
        ).with_observables(observables)

    @classmethod
    def from_json(cls, body: Mapping[str, Any]) -> Frame:
        """Build a frame from the JSON answer of ``GET /api/v1/sessions/{id}/frame``."""
        positions = np.asarray(body["positions"], dtype=np.float32)
        if positions.size == 0:
            positions = positions.reshape(0, 3)
        if positions.ndim != 2 or positions.shape[1] != 3:
            raise ValueError(f"positions must be n x 3, got shape {positions.shape}")
        n = positions.shape[0]
        strain: npt.NDArray[np.float32] | None = None
        if body.get("strain_energy") is not None:
            strain = np.asarray(body["strain_energy"], dtype=np.float32)
            if strain.shape != (n,):
                raise ValueError(f"strain_energy must have {n} values, got shape {strain.shape}")
        observables = body.get("observables")
        return cls(
            step=int(body["step"]),
            time=float(body["time"]),
            particles=n,
            positions=positions,
            strain_energy=strain,
            observables=dict(observables) if isinstance(observables, Mapping) else None,
            state_hash=body.get("state_hash"),
        )
