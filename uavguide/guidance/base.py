"""The interface every guidance law implements."""

from __future__ import annotations

from typing import Protocol

from uavguide.types import GuidanceOutput, VehicleState


class GuidanceLaw(Protocol):
    """A guidance law: maps the vehicle state at ``state.t_s`` to a command.

    Implementations hold parameters (and, if they must, explicit internal state
    advanced only by ``step``); they never read a clock or do I/O.
    """

    name: str

    def step(self, state: VehicleState) -> GuidanceOutput:
        ...
