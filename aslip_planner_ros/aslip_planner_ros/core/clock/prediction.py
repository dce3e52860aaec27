"""A step prepared a step ahead: what a plan predicts of the next apex (no ROS).

Every case of a robust plan reaches the same next apex (its goal, to the
solver's tolerance) from any ground offset in the case range, and with the
apex hold (readout.apex_hold) with the same leg state. So the next step's
start is known when a plan is made, and its plan can be solved while the
robot runs this one. When the robot reaches that apex, the request is
compared with the prediction: within Tolerance, the prepared plan answers it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

# Nondimensional (l0, sqrt(g l0)): the goal a prepared plan was made for must
# be the request's to within this (a goal that changed invalidates it).
GOAL_MATCH = 1e-9
# A step prepared two ahead starts where the plan before it ends, not where
# the robot will be: an open-loop step passes most of a start-speed error on,
# so kept unchecked such errors add up step after step until a request misses
# its prediction. It is kept only while the plan before it, run from the apex
# it answered, predicts its start within this fraction of the tolerance;
# otherwise it is prepared again from there (which steers the error out).
KEEP_FRACTION = 0.25


@dataclass(frozen=True)
class Tolerance:
    """Largest request - prediction accepted (nondimensional)."""

    height: float = 0.005  # [l0]
    speed: float = 3.2e-4  # [sqrt(g l0)]
    leg: float = 1e-6  # set point [l0]
    leg_rate: float = 3e-7  # its rate [sqrt(g l0)]

    def scaled(self, factor: float) -> Tolerance:
        return Tolerance(*(factor * getattr(self, f.name) for f in fields(self)))


# How far a request's apex may lie from a prepared step's start for that step
# to be its interim answer, when no plan for the request is ready in time
# [l0, sqrt(g l0)] (the leg state as the node's Tolerance says). A start-height
# error is a ground offset of the other sign, which the robust cases cover:
# within 0.02 of the default +-0.1 the plan keeps every apex error near 1e-5
# at ground offsets of +-0.08. A speed error is passed on, about twice over,
# to the next apex. Over 8 wide pairs with height and speed errors of +-0.05
# each, at ground offsets of -0.08, 0 and 0.08: no fall in 216 simulations,
# apex errors of at most 0.16, against a fall for no answer at all.
INTERIM_TOLERANCE = Tolerance(height=0.05, speed=0.05)


@dataclass(frozen=True)
class Prediction:
    """The next step's start as a plan predicts it, and the goal its prepared
    plan goes to (nondimensional)."""

    start: tuple  # next apex (height above the ground it lands on, speed): the plan's
    # goal, or where the plan runs to from the apex it was answered at
    # (simulated on the expected ground)
    leg: tuple  # (r0, r0') held there
    goal: tuple  # goal the prepared plan is made towards

    @classmethod
    def of(cls, plan, goal, apex=None, reached=None) -> Prediction | None:
        """The prediction a plan makes when run from apex (None: from its own
        start), towards goal; reached: next_apex(plan, apex) where already
        found (it is a simulation where apex is off the plan's start). None:
        its leg state at the next apex is not known (no apex hold), or it is
        a stand-in plan, which is not robust."""
        leg = plan.setpoint.held_leg
        if leg is None or not plan.robust:
            return None
        reached = next_apex(plan, apex) if reached is None else tuple(reached)
        return cls(reached, leg, tuple(goal))

    def errors(self, start, leg) -> tuple:
        """(height, speed, set point, rate) of a request minus the prediction;
        NaN for the leg when the request carries none."""
        dh, dv = start[0] - self.start[0], start[1] - self.start[1]
        if leg is None:
            return dh, dv, math.nan, math.nan
        return dh, dv, leg[0] - self.leg[0], leg[1] - self.leg[1]

    def same_step(self, leg, goal, tol: Tolerance) -> bool:
        """Whether a request with this leg state and goal asks for the step
        prepared (its start apex aside)."""
        if leg is None or any(abs(a - b) > GOAL_MATCH for a, b in zip(goal, self.goal)):
            return False
        return abs(leg[0] - self.leg[0]) <= tol.leg and abs(leg[1] - self.leg[1]) <= tol.leg_rate

    def holds(self, start, leg, goal, tol: Tolerance) -> bool:
        """Whether the prepared plan may answer a request from start and leg towards goal."""
        if not self.same_step(leg, goal, tol):
            return False
        dh, dv, _, _ = self.errors(start, leg)
        return abs(dh) <= tol.height and abs(dv) <= tol.speed


def runs_off_start(plan, apex) -> bool:
    """Whether plan is run from an apex other than its own start: next_apex
    then simulates it (0.2-0.5 s of Python on a machine of this kind)."""
    return apex is not None and tuple(apex) != tuple(plan.start)


def next_apex(plan, apex=None) -> tuple:
    """The apex plan reaches on the ground it expects when run from apex (the
    measured one, which may differ a little from the plan's start; None: its
    start): its goal, corrected for the part of a start error that an
    open-loop step passes on (a start-speed error mostly). The goal where the
    simulation does not get there."""
    from ..requests import PlanningError, check_apex
    from ..simulate import simulate

    if not runs_off_start(plan, apex):
        return tuple(plan.goal)
    error = (apex[0] - plan.start[0], apex[1] - plan.start[1])
    res = simulate(plan, 0.0, start_error=error)
    if not res.success:
        return tuple(plan.goal)
    try:
        return check_apex("start", (res.apex_height, res.apex_speed))
    except PlanningError:
        return tuple(plan.goal)
