"""Request checks and the error codes every layer answers with (no CasADi here,
so the ROS layer can check a request before handing it to the solver)."""

from __future__ import annotations

import math
from dataclasses import dataclass


class ErrorCode:
    """The one set of answer codes of the core, the planner node and the simulator."""

    SUCCESS = "SUCCESS"  # a plan (also a flagged fallback one)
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
    CANCELED = "CANCELED"  # node: the caller canceled the request (action), or shutdown
    INVALID_STAMP = "INVALID_STAMP"  # node: the start apex has no time (header stamp 0)
    INVALID_FRAME = "INVALID_FRAME"  # node: an apex in a frame other than the documented one

    ALL = (
        SUCCESS,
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
        INVALID_STAMP,
        INVALID_FRAME,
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
class StepRequest:
    """One step asked of the planner: the one type from a request message to
    the core and back (the node decodes one, its solver process plans it,
    solve.solver and the methods pass it on). Units of the core (l0 = m = g = 1).

    start, goal: (height [l0], forward speed [sqrt(g l0)]) of the start and
        goal apex, above the ground the step starts on.
    leg: (r0 [l0], r0' [sqrt(g l0)]) of the actuator at the start apex, or
        None: a free leg the step must return to.
    budget_s: wall-clock seconds the answer may take (None: unbounded).
    frame: the frame the apexes were given in (the caller's; the core plans
        in one plane and keeps it for the answer).
    """

    start: tuple
    goal: tuple
    leg: tuple | None = None
    budget_s: float | None = None
    frame: str = ""

    def checked(self, model, limits: RequestLimits | None = None) -> StepRequest:
        """The request with start, goal and leg as floats, checked
        (check_apex against limits, RequestLimits() by default; check_leg:
        PlanningError INVALID_STATE / INVALID_GOAL)."""
        limits = limits or RequestLimits()
        leg = None if self.leg is None else check_leg(self.leg, model)
        return StepRequest(
            check_apex("start", self.start, limits),
            check_apex("goal", self.goal, limits),
            leg,
            self.budget_s,
            self.frame,
        )

    def with_leg(self, leg) -> StepRequest:
        return StepRequest(self.start, self.goal, leg, self.budget_s, self.frame)

    def towards(self, goal) -> StepRequest:
        return StepRequest(self.start, tuple(goal), self.leg, self.budget_s, self.frame)


@dataclass(frozen=True)
class RequestLimits:
    """Apex states the planner accepts [l0, sqrt(g l0)] (a robot's own:
    robot.RobotDescription.apex_height_range, apex_speed_range)."""

    height: tuple = (0.75, 2.0)
    speed: tuple = (0.0, 3.0)

    def validate(self) -> None:
        for name in ("height", "speed"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
                raise ValueError(
                    f"accepted apex {name} range must be 0 <= low < high, got {[lo, hi]}"
                )
        if self.height[0] <= 0.5:
            # The body must clear the ground with the leg at its shortest.
            raise ValueError(f"accepted apex heights must start above 0.5 l0, got {self.height[0]}")


def check_apex(name: str, apex, limits: RequestLimits = RequestLimits(), units=None) -> tuple:
    """(height, speed) as floats, or PlanningError INVALID_STATE (start) /
    INVALID_GOAL (anything else). With units (model.Units), the message quotes
    the values in SI, as the caller gave them."""
    q = _quantity(units)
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
            code,
            f"{name} apex height {q(h, 'length')} is too low for the leg "
            f"(minimum {q(lo, 'length')})",
        )
    if h > hi:
        raise PlanningError(code, f"{name} apex height {q(h, 'length')} is above {q(hi, 'length')}")
    lo, hi = limits.speed
    if not lo <= v <= hi:
        raise PlanningError(
            code,
            f"{name} forward speed {q(v, 'speed')} is outside [{q(lo, 'speed')}, {q(hi, 'speed')}]",
        )
    return h, v


LEG_SPEED_MAX = 3.0  # largest |r0'| accepted at an apex [sqrt(g l0)]


def check_leg(leg, model) -> tuple:
    """(r0, r0') of the leg at the start apex as floats, or PlanningError
    INVALID_STATE: finite, r0 within the set-point range of model
    (ModelParams), |r0'| at most its rate_max (LEG_SPEED_MAX where it has none)."""
    try:
        r0, dr0 = (float(leg[0]), float(leg[1]))
    except (TypeError, ValueError, IndexError):
        raise PlanningError(
            ErrorCode.INVALID_STATE, f"leg must be (r0, r0'), got {leg!r}"
        ) from None
    if not (math.isfinite(r0) and math.isfinite(dr0)):
        raise PlanningError(ErrorCode.INVALID_STATE, f"leg state has a non-finite value: {leg}")
    if not model.r0_min <= r0 <= model.r0_max:
        raise PlanningError(
            ErrorCode.INVALID_STATE,
            f"leg set point {r0:g} is outside [{model.r0_min:g}, {model.r0_max:g}]",
        )
    limit = getattr(model, "rate_max", 0.0) or LEG_SPEED_MAX
    if abs(dr0) > limit:
        raise PlanningError(
            ErrorCode.INVALID_STATE, f"leg set-point speed {dr0:g} is beyond +-{limit:g}"
        )
    return r0, dr0


_SI_UNIT = {"length": "m", "speed": "m/s"}
_NONDIM_UNIT = {"length": "l0", "speed": "sqrt(g l0)"}


def _quantity(units):
    """Formats a nondimensional value: as is, or in SI with the scale beside it."""

    def fmt(value: float, kind: str) -> str:
        if units is None:
            return f"{value:g}"
        si = units.to_si(value, kind)
        return f"{si:.4g} {_SI_UNIT[kind]} ({value:.4g} {_NONDIM_UNIT[kind]})"

    return fmt


def failure_code(status: str) -> str:
    """The ErrorCode of an IPOPT return status that is not a success."""
    if "Time_Exceeded" in status or "User_Requested_Stop" in status:
        return ErrorCode.TIMEOUT
    if "Infeasible" in status or "Restoration_Failed" in status:
        return ErrorCode.INFEASIBLE
    return ErrorCode.NOT_CONVERGED
