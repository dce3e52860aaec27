"""How hard and how crouched a gait is: the figures a plan reports, and the
optional limits on them that the NLP imposes.

Figures (nondimensional, as in model.py), over the stance of a case:
    peak_leg_force   largest axial leg force [m g]
    min_leg_length   shortest body-to-foot distance r [l0] (the crouch)
    max_compression  largest spring compression r0 - r [l0]
A plan reports them per case and their worst over the cases (robust plans).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import model as mdl

METRICS = ("peak_leg_force", "min_leg_length", "max_compression")


@dataclass(frozen=True)
class GaitLimits:
    """Optional bounds on a gait; 0 = no bound (the NLP then has no such row).

    max_leg_force [m g], min_leg_length [l0], max_compression [l0]: imposed in
        every case at each stance node and, with Hermite-Simpson collocation, at
        each interval's midpoint (the collocation's own interior point).
    apex_leg_length [l0]: preferred set point at the goal apex; the NLP adds
        apex_leg_weight * (r0_end - apex_leg_length)^2 to its cost (a
        preference, not a bound: a step that cannot meet it still plans). With
        the leg state carried from step to step, each step's end is the next
        one's start, so a closed loop settles at the preferred leg.
    """

    max_leg_force: float = 0.0
    min_leg_length: float = 0.0
    max_compression: float = 0.0
    apex_leg_length: float = 0.0
    apex_leg_weight: float = 1.0

    def validate(self, model: mdl.ModelParams) -> None:
        checks = {
            "max_leg_force": self.max_leg_force == 0 or self.max_leg_force > 0,
            "min_leg_length": 0 <= self.min_leg_length < model.r0_max,
            "max_compression": 0 <= self.max_compression < model.r0_max,
            "apex_leg_length": self.apex_leg_length == 0
            or model.r0_min <= self.apex_leg_length <= model.r0_max,
            "apex_leg_weight": self.apex_leg_weight > 0,
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not (ok and math.isfinite(value)):
                raise ValueError(f"gait limit {name}={value!r} is out of range")

    @property
    def active(self) -> bool:
        return any((self.max_leg_force, self.min_leg_length, self.max_compression))


def stance_force(p: mdl.ModelParams, body, setpoint, ground=None, deflection=None):
    """(leg force, leg length) at stance samples (body 4 x N relative to the
    undeflected contact point, set point 2 x N); on compliant ground
    (model.Ground) with the contact point's deflection (1 x N)."""
    state = list(body)
    if ground is not None and not ground.rigid:
        state.append(np.asarray(deflection).ravel())
    _, force, length = mdl.stance(p, ground, state, setpoint[0], setpoint[1])
    return force, length


def stance_figures(p: mdl.ModelParams, body, setpoint, ground=None, deflection=None) -> dict:
    """METRICS of one stance from its samples (see stance_force)."""
    force, r = stance_force(p, body, setpoint, ground, deflection)
    return {
        "peak_leg_force": float(np.max(force)),
        "min_leg_length": float(np.min(r)),
        "max_compression": float(np.max(setpoint[0] - r)),
    }


def worst(per_case: list) -> dict:
    """The worst of each figure over the cases."""
    pick = {"peak_leg_force": max, "min_leg_length": min, "max_compression": max}
    return {k: float(pick[k](c[k] for c in per_case)) for k in METRICS}
