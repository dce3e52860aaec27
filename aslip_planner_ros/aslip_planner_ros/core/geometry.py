"""Where a plan's cases go, in one frame for all of them: what a viewer draws.

Frame: x forward from the start apex, z up from the ground the robot expects
(the estimate's; a case whose ground is lower by its drop has its ground at
z = -drop). Leg units (l0). The cases' own samples (plan.CaseTrajectory) put
their ground at y = 0, so z = y - drop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .plan import CaseTrajectory, Plan

STANCE = 1  # CaseTrajectory.phase of stance (0 descent, 2 ascent)


@dataclass(frozen=True)
class CaseGeometry:
    """One case's path and events in the common frame [l0]."""

    drop: float  # its ground's depth below the expected ground
    time: np.ndarray  # since the start apex [sqrt(l0/g)]
    x: np.ndarray  # body
    z: np.ndarray
    touchdown: tuple  # body (x, z) at touchdown
    liftoff: tuple  # body (x, z) at lift-off
    foot: tuple  # foot contact (x, z): on the case's ground
    apex: tuple  # body (x, z) at the end apex

    @property
    def ground_z(self) -> float:
        return -self.drop


def case_geometry(case: CaseTrajectory) -> CaseGeometry:
    """A case's body path, touchdown, lift-off, foot and end apex. The foot
    is where the leg at the touchdown angle meets the ground (model: x_foot
    = x + L sin(theta) with L cos(theta) the body's height above it)."""
    drop = float(case.case.drop)
    x = np.asarray(case.x, float)
    z = np.asarray(case.y, float) - drop
    phase = np.asarray(case.phase)
    stance = np.flatnonzero(phase == STANCE)
    td, lo = int(stance[0]), int(stance[-1])
    height = float(case.y[td])  # above the case's ground
    foot_x = float(x[td]) + height * math.tan(float(case.theta))
    return CaseGeometry(
        drop=drop,
        time=np.asarray(case.time, float),
        x=x,
        z=z,
        touchdown=(float(x[td]), float(z[td])),
        liftoff=(float(x[lo]), float(z[lo])),
        foot=(foot_x, -drop),
        apex=(float(x[-1]), float(z[-1])),
    )


def plan_geometry(plan: Plan) -> list:
    """CaseGeometry of every case, the nominal first."""
    return [case_geometry(c) for c in plan.cases]
