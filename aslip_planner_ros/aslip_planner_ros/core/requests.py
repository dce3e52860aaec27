"""Request checks and the error codes every layer answers with (no CasADi here,
so the ROS layer can check a request before handing it to the solver)."""

from __future__ import annotations

import math
from dataclasses import dataclass


class ErrorCode:
    """The one set of answer codes of the core, the planner node and the simulator."""

    NO_STATE = "NO_STATE"  # node: no apex_state received yet
    NO_GOAL = "NO_GOAL"  # node: no goal received yet
    INVALID_STATE = "INVALID_STATE"  # start apex malformed or outside RequestLimits
    INVALID_GOAL = "INVALID_GOAL"  # goal apex malformed or outside RequestLimits
    INVALID_PARAMETERS = "INVALID_PARAMETERS"  # planner settings (node) or PlannerConfig
    INFEASIBLE = "INFEASIBLE"  # IPOPT found the step locally infeasible
    NOT_CONVERGED = "NOT_CONVERGED"  # IPOPT stopped without a solution
    TIMEOUT = "TIMEOUT"  # the time budget ran out before a plan was ready
    BUSY = "BUSY"  # node: a plan is being solved
    INTERNAL = "INTERNAL"  # node: anything unexpected (the node keeps serving)
    INACTIVE = "INACTIVE"  # node: not in the lifecycle state active
    CANCELED = "CANCELED"  # node: the caller canceled the request (action)

    ALL = (
        NO_STATE,
        NO_GOAL,
        INVALID_STATE,
        INVALID_GOAL,
        INVALID_PARAMETERS,
        INFEASIBLE,
        NOT_CONVERGED,
        TIMEOUT,
        BUSY,
        INTERNAL,
        INACTIVE,
        CANCELED,
    )


class PlanningError(Exception):
    """A request the planner cannot turn into a plan; code is an ErrorCode.

    fallback, when set, is a plan of another kind that the caller allowed
    (see plan_step's fallback): usable, but not what was asked for."""

    def __init__(self, code: str, message: str, stats=None, fallback=None):
        super().__init__(message)
        self.code = code
        self.stats = stats
        self.fallback = fallback


@dataclass(frozen=True)
class RequestLimits:
    """Apex states the planner accepts [l0, sqrt(g l0)]."""

    height: tuple = (0.75, 2.0)
    speed: tuple = (0.0, 3.0)


def check_apex(name: str, apex, limits: RequestLimits = RequestLimits()) -> tuple:
    """(height, speed) as floats, or PlanningError INVALID_STATE (start) /
    INVALID_GOAL (anything else)."""
    code = ErrorCode.INVALID_STATE if name == "start" else ErrorCode.INVALID_GOAL
    try:
        h, v = (float(apex[0]), float(apex[1]))
    except (TypeError, ValueError, IndexError):
        raise PlanningError(code, f"{name} must be (height, speed), got {apex!r}") from None
    if not (math.isfinite(h) and math.isfinite(v)):
        raise PlanningError(code, f"{name} has a non-finite value: ({h}, {v})")
    lo, hi = limits.height
    if h < lo:
        raise PlanningError(
            code, f"{name} apex height {h:g} is too low for the leg (minimum {lo:g})"
        )
    if h > hi:
        raise PlanningError(code, f"{name} apex height {h:g} is above {hi:g}")
    lo, hi = limits.speed
    if not lo <= v <= hi:
        raise PlanningError(code, f"{name} forward speed {v:g} is outside [{lo:g}, {hi:g}]")
    return h, v


def failure_code(status: str) -> str:
    """The ErrorCode of an IPOPT return status that is not a success."""
    if "Time_Exceeded" in status or "User_Requested_Stop" in status:
        return ErrorCode.TIMEOUT
    if "Infeasible" in status or "Restoration_Failed" in status:
        return ErrorCode.INFEASIBLE
    return ErrorCode.NOT_CONVERGED
