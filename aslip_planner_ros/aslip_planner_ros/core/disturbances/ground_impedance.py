"""Ground impedance: the ground under the foot is a spring-damper in series
with the leg (model.Ground) instead of rigid."""

from __future__ import annotations

import math

import numpy as np

from .. import gait
from ..model import Ground
from .base import DisturbanceKind, Param


class GroundImpedance(DisturbanceKind):
    name = "ground_impedance"
    always_written = True
    text = "soft ground: a spring-damper under the foot"
    params = (
        Param("ground_stiffness", math.inf, "m g / l0", "ground stiffness; inf = rigid"),
        Param("ground_damping", 0.0, "m sqrt(g / l0)", "ground damping"),
    )

    def ground(self, values, ground):
        k = values["ground_stiffness"]
        if isinstance(k, (int, float)) and math.isinf(k):
            return ground  # rigid
        return Ground(k, values["ground_damping"])

    def nlp_value(self, name, value):
        # A rigid case's stiffness is 0 in the NLP's parameters, unused there
        # (whether a case's ground is compliant is the NLP's structure).
        return 0.0 if name == "ground_stiffness" and math.isinf(value) else value

    def seed_case(self, model, values, case):
        """The same body motion, the ground deflected as a static spring
        under the rigid step's vertical force (the NLP then finds the
        compliant motion)."""
        if self.ground(values, Ground()).rigid:
            return case
        stance = dict(case["stance"])
        body, sp = stance["body"], stance["setpoint"]
        force, r = gait.stance_force(model, body, sp)
        d = np.maximum(force, 0.0) * body[1] / r / values["ground_stiffness"]
        stance["deflection"] = d[None, :]
        return {**case, "stance": stance}

    def validate(self, values):
        Ground(values["ground_stiffness"], values["ground_damping"]).validate()

    def label(self, values):
        if not self.is_set(values):
            return ""
        return f"ground k {values['ground_stiffness']:g} b {values['ground_damping']:g}"

    def to_json(self, name, value):
        return None if name == "ground_stiffness" and math.isinf(value) else value

    def from_json(self, name, value):
        return math.inf if value is None else float(value)
