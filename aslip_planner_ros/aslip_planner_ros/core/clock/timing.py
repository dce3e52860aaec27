"""The robot's clock: by when a step's plan must be in force (no ROS here).

A running robot does not wait for its planner: the foot lands when the body
has fallen far enough, plan or no plan. The deadline of a plan made at an apex
is the earliest touchdown the actuator can make from there, over the ground
heights the plan is made for.
"""

from __future__ import annotations

import math

from ..model import ModelParams

# Kept back from the touchdown deadline [s]: the answer's transport to the
# actuator and its switch to the new plan.
TOUCHDOWN_MARGIN_S = 0.02
# The shortest budget the deadline rule gives [s] (a foot that may already be
# at the ground still gets an answer: a plan that arrives in stance takes over there).
MIN_DEADLINE_S = 0.02


def earliest_touchdown(
    start_height: float, leg: tuple, highest_ground: float, model: ModelParams = ModelParams()
) -> float:
    """Earliest time after the apex [sqrt(l0/g)] at which the foot can reach
    ground highest_ground [l0] above the expected one: the body falls from
    start_height [l0] with no vertical speed, and the leg points straight down
    (the longest reach) at its set point continuing from leg = (r0, r0')
    (growing at r0' when r0' > 0, at most r0_max). 0 when the foot is already there."""
    r0, dr0 = float(leg[0]), max(float(leg[1]), 0.0)

    def gap(t: float) -> float:
        return start_height - 0.5 * t * t - min(model.r0_max, r0 + dr0 * t) - highest_ground

    if gap(0.0) <= 0.0:
        return 0.0
    lo, hi = 0.0, math.sqrt(2.0 * max(start_height - highest_ground, 0.0)) + 1e-9
    for _ in range(60):  # gap falls monotonically in t: bisection
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gap(mid) > 0.0 else (lo, mid)
    return hi
