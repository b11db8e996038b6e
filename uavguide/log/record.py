"""In-memory flight records: what a flight produced, as columns of numpy arrays.

A :class:`FlightLog` is one mission flown once per initial state ("run").  Each
:class:`RunRecord` holds *channels*; a channel is a dict of equal-length 1-D
arrays keyed by field name, sampled at the guidance rate.  The standard channels
mirror the core records field for field:

* ``state``: the fields of :class:`uavguide.types.VehicleState` (``t_s`` first)
* ``command``: the fields of :class:`uavguide.types.AttitudeCommand`
  (``thrust`` is NaN when the command leaves thrust to the autopilot; booleans
  are stored as bool arrays)
* ``diagnostics``: the fields of :class:`uavguide.types.GuidanceDiagnostics`
  plus ``t_s`` and ``guidance_step_us`` (wall-clock cost of the law, a timing
  figure that differs run to run)

Other channels (e.g. ``surfaces`` from the JSBSim model) may be added; each must
carry a ``t_s`` column.  ``FlightLog.meta`` and ``FlightLog.path`` are JSON-able
dicts (mission name, law, model, home point, guidance rate; the path spec).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavguide.types import AttitudeCommand, GuidanceDiagnostics, VehicleState

STATE_FIELDS: tuple[str, ...] = tuple(VehicleState._fields)
COMMAND_FIELDS: tuple[str, ...] = tuple(AttitudeCommand._fields)
DIAGNOSTIC_FIELDS: tuple[str, ...] = ("t_s",) + tuple(GuidanceDiagnostics._fields) + (
    "guidance_step_us",)
BOOL_FIELDS = frozenset({"roll_saturated", "pitch_saturated", "singular"})


@dataclass
class RunRecord:
    """One flight from one initial state."""

    name: str
    channels: dict[str, dict[str, np.ndarray]]
    status: str = "completed"

    def channel(self, name: str) -> dict[str, np.ndarray]:
        return self.channels[name]

    @property
    def t_s(self) -> np.ndarray:
        return self.channels["state"]["t_s"]


@dataclass
class FlightLog:
    """A whole mission's flight: metadata, the path spec and one record per run."""

    meta: dict[str, Any]
    path: dict[str, Any]
    runs: list[RunRecord] = field(default_factory=list)

    def run(self, name: str) -> RunRecord:
        for r in self.runs:
            if r.name == name:
                return r
        raise KeyError(f"no run named {name!r}; runs: {[r.name for r in self.runs]}")
