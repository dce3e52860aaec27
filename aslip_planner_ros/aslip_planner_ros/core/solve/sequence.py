"""Goals beyond one step: plan towards them through intermediate apexes.

A goal is asked of one step only while it lies within StepBounds of the start
(the changes the planner is tested for: the wide sample's). Farther goals, and
goals one step cannot reach (INFEASIBLE or NOT_CONVERGED), are split into n
equal steps (intermediate apexes evenly spaced in height and speed), n the
fewest the bounds allow; when a step of the split does not solve, n grows by
one, at most EXTRA_STEPS times. Each step is a full plan (robust when the
method is), from the leg state the one before it ends with.

plan_towards gives the first step (what a robot executes before it asks
again at the next apex); plan_sequence gives every step to the goal.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from ..requests import ErrorCode, PlanningError, check_apex
from .solver import plan_step_raw

# Failures after which a goal is split into more steps.
SPLIT_CODES = (ErrorCode.INFEASIBLE, ErrorCode.NOT_CONVERGED)
EXTRA_STEPS = 2  # how many more steps than the bounds ask for are tried
MAX_STEPS = 20  # longest sequence planned


@dataclass(frozen=True)
class StepBounds:
    """Largest change one step is asked to make (nondimensional)."""

    height: float = 0.15  # apex height [l0]
    speed: float = 0.6  # forward speed [sqrt(g l0)]

    def validate(self) -> None:
        for name in ("height", "speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"step bound {name} must be positive, got {value!r}")


def steps_needed(start, goal, bounds: StepBounds = StepBounds()) -> int:
    """Fewest equal steps from start to goal within the bounds."""
    ratios = (abs(goal[0] - start[0]) / bounds.height, abs(goal[1] - start[1]) / bounds.speed)
    return max(1, *(math.ceil(r - 1e-9) for r in ratios))


def waypoint(start, goal, n: int) -> tuple:
    """The first of n equal steps from start to goal."""
    return tuple(s + (g - s) / n for s, g in zip(start, goal))


def end_leg(plan) -> tuple:
    """The plan's set point and rate at its goal apex (the nominal case's end),
    where the next step starts."""
    r0, dr0, _ = plan.setpoint.evaluate(plan.nominal.duration)
    return float(r0), float(dr0)


def plan_towards(
    config,
    start,
    goal,
    library=None,
    budget_s=None,
    fallback="none",
    leg=None,
    bounds: StepBounds = StepBounds(),
):
    """(plan, raw) of the first step towards goal; plan.steps_to_goal says how
    many steps the split has (1: this plan reaches the goal) and
    plan.final_goal what it is. Raises PlanningError as plan_step does."""
    limits = config.apex_limits
    start, goal = check_apex("start", start, limits), check_apex("goal", goal, limits)
    bounds.validate()
    t0 = time.perf_counter()
    first = steps_needed(start, goal, bounds)
    last_error = None
    for n in range(first, min(first + EXTRA_STEPS, MAX_STEPS) + 1):
        left = None if budget_s is None else budget_s - (time.perf_counter() - t0)
        if left is not None and left <= 0:
            break
        # The leg state is reset only as a last resort (after every split).
        try:
            plan, raw = plan_step_raw(
                config, start, waypoint(start, goal, n), library, left, fallback, leg, False
            )
        except PlanningError as exc:
            if exc.code not in SPLIT_CODES:
                raise
            last_error = exc
            continue
        return _mark(plan, goal, n), raw
    if leg is None or last_error is None:
        raise last_error or PlanningError(ErrorCode.TIMEOUT, "the time budget ran out")
    left = None if budget_s is None else max(budget_s - (time.perf_counter() - t0), 0.05)
    step_goal = waypoint(start, goal, first)
    plan, raw = plan_step_raw(config, start, step_goal, library, left, fallback, leg)
    return _mark(plan, goal, first), raw


def _mark(plan, goal, n: int):
    plan.steps_to_goal, plan.final_goal = n, tuple(goal)
    return plan


def plan_sequence(
    config, start, goal, library=None, leg=None, bounds: StepBounds = StepBounds(), progress=None
) -> list:
    """Every step from start to goal: plan_towards from each reached apex (the
    nominal case ends exactly at its goal apex) with the leg state the step
    before ends with. progress(plan), if given, is called after each step."""
    plans, apex = [], check_apex("start", start, config.apex_limits)
    while len(plans) < MAX_STEPS:
        plan, _ = plan_towards(config, apex, goal, library, leg=leg, bounds=bounds)
        plans.append(plan)
        if progress is not None:
            progress(plan)
        if plan.steps_to_goal == 1:
            return plans
        apex, leg = plan.goal, end_leg(plan)
    raise PlanningError(
        ErrorCode.INFEASIBLE, f"the goal {tuple(goal)} is not reached in {MAX_STEPS} steps"
    )
