"""Ground height: the ground is higher (or lower) than the robot expects,
the paper's disturbance."""

from __future__ import annotations

from .base import DisturbanceKind, Param


class GroundHeight(DisturbanceKind):
    name = "ground_height"
    always_written = True
    text = "ground higher than expected (a step up), the paper's cases"
    params = (Param("offset", 0.0, "l0", "ground height error, positive = higher than expected"),)

    def start(self, values, h, v):
        # The case's frame has its own ground at y = 0.
        return h - values["offset"], v

    def ground_height(self, values):
        return values["offset"]

    def label(self, values):
        return f"offset {values['offset']:+.3f}"  # always: the cases' first column
