"""What a disturbance kind is: the one interface the cases (cases.CaseSpec),
the NLP, the seeds and the simulation ask of it (the disturbance seam).

A kind says how a case's world differs from the estimate in a few numbers
(its Params) and what those numbers do, each hook once for the NLP and the
simulation alike: where the case's start apex lies in its own frame (start),
the ground under its foot (ground), how much higher that ground is than
expected (ground_height: the simulation's frame and records), and how a
cold solve's seed of a case is adapted to it (seed_case). The hooks take a
mapping of every registered parameter to its value: numbers, or the NLP's
CasADi symbols (start and ground; everything in them is plain arithmetic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Param:
    """One number of a disturbance kind.

    default: the value of a case without this disturbance (the nominal one's).
    unit: in leg units (model.py), stated once here.
    """

    name: str
    default: float
    unit: str
    text: str


class DisturbanceKind:
    """One kind of disturbance; a subclass per module of this folder,
    registered in disturbances.KINDS (or by disturbances.register)."""

    name = ""
    params: tuple = ()
    text = ""
    # A case's record (CaseSpec.to_dict: plan files, simulation records)
    # holds this kind's parameters always, or only where the case sets them,
    # so that a file of cases without the kind reads where the kind is not
    # registered. The package's kinds: always (the file format since plan
    # version 3).
    always_written = False

    def start(self, values, h, v) -> tuple:
        """(height, speed) of the case's true start apex in its own frame
        (above its own ground) from the one before this kind's change."""
        return h, v

    def ground(self, values, ground):
        """The ground under the foot (model.Ground) from the one before."""
        return ground

    def ground_height(self, values) -> float:
        """How much higher than expected this kind puts the ground [l0]."""
        return 0.0

    def flight_key(self, values) -> tuple:
        """What besides the start height above its ground sets when and at
        which angle a case touches down. Cases of one drop and one key share
        a touchdown (cases.touchdown_twin); () where the kind changes nothing
        of the flight but the start apex (a speed changes only the horizontal
        motion, which the angle-by-time schedule does not see)."""
        return ()

    def nlp_value(self, name: str, value: float) -> float:
        """The parameter's value in the NLP's parameter vector (a number)."""
        return value

    def seed_case(self, model, values, case: dict) -> dict:
        """A rigid-ground case seed (per-phase arrays, problem.read_case's)
        made fit for this case: the default takes it as it is."""
        return case

    def validate(self, values) -> None:
        """ValueError for values this kind cannot plan or simulate. The
        default: every parameter finite with |value| < 0.5 (half a leg)."""
        for p in self.params:
            v = values[p.name]
            if not (math.isfinite(v) and abs(v) < 0.5):
                raise ValueError(f"case {p.name} {v!r} must be finite with |value| < 0.5")

    def is_set(self, values) -> bool:
        return any(values[p.name] != p.default for p in self.params)

    def label(self, values) -> str:
        """A short text of this kind's values where they are set, else ""."""
        if not self.is_set(values):
            return ""
        return ", ".join(f"{p.name} {values[p.name]:+.3f}" for p in self.params)

    def to_json(self, name: str, value: float):
        """The value as JSON can hold it (no infinities)."""
        return value

    def from_json(self, name: str, value) -> float:
        return float(value)
