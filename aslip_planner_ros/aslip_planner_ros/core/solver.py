"""The planner's entry point at its documented path: solve.solver, re-exported."""

from .solve.solver import (  # noqa: F401
    ErrorCode,
    PlanningError,
    RequestLimits,
    check_apex,
    plan_step,
    plan_step_raw,
    prepare,
    solve_failure,
    solve_min_effort,
)
