"""A plan's statistics and the simulator's step results."""

from __future__ import annotations

import math

from aslip_planner_interfaces.msg import (
    PlanStatistics,
    StepResult,
)

from ...core.model import Units
from ...core.plan import Plan
from .stamps import (
    ns_to_stamp,
)


def statistics_msg(
    plan: Plan | None, latency: float, budget, failed_stats=None, units: Units | None = None
) -> PlanStatistics:
    """Statistics of a plan (or, without one, of the failed solve's stats dict);
    units convert the plan's gait figures and step goal to SI."""
    msg = PlanStatistics(latency=float(latency), time_budget=-1.0 if budget is None else budget)
    for name in (*GAIT_FIELDS, "step_goal_height", "step_goal_speed", *PREDICTION_FIELDS):
        setattr(msg, name, math.nan)
    if plan is not None:
        s = plan.solver
        msg.method, msg.fallback = plan.method, plan.fallback or ""
        msg.source = "fallback" if plan.fallback else "planned"
        # Robust only with its disturbance cases (cases[0] is the nominal).
        msg.robust = plan.robust
        msg.start_leg = plan.start_leg
        msg.warm_start, msg.hessian, msg.solver_status = bool(s.warm_start), s.hessian, s.status
        msg.iterations, msg.solve_time = max(int(s.iterations), 0), float(s.wall_time)
        msg.constraint_violation = float(s.constraint_violation)
        _plan_figures(msg, plan, units or Units())
    elif failed_stats:
        msg.solver_status = str(failed_stats.get("status", ""))
        msg.iterations = max(int(failed_stats.get("iterations", 0)), 0)
        msg.solve_time = float(failed_stats.get("wall_time", 0.0))
        msg.constraint_violation = float(failed_stats.get("constraint_violation", 0.0))
    return msg


GAIT_FIELDS = {"peak_leg_force": "force", "min_leg_length": "length", "max_compression": "length"}
# PlanStatistics fields of core.clock.prediction.Prediction.errors (height, speed, set point)
PREDICTION_FIELDS = {
    "prediction_height_error": "length",
    "prediction_speed_error": "speed",
    "prediction_leg_error": "length",
}


def mark_source(msg: PlanStatistics, source: str, errors, units: Units) -> PlanStatistics:
    """Set where a plan came from (msg.method empty: no plan, no source) and
    the request's prediction errors (nondimensional; None: no prediction)."""
    if msg.method and msg.source != "fallback":  # a stand-in says so whatever it stood in for
        msg.source = source
    for (name, kind), value in zip(PREDICTION_FIELDS.items(), errors or ()):
        setattr(msg, name, float(units.to_si(value, kind)))
    return msg


def _plan_figures(msg: PlanStatistics, plan: Plan, units: Units) -> None:
    worst = plan.gait.get("worst", {})
    for name, kind in GAIT_FIELDS.items():
        if name in worst:
            setattr(msg, name, float(units.to_si(worst[name], kind)))
    msg.steps_to_goal = max(int(plan.steps_to_goal), 1)
    msg.step_goal_height = float(units.to_si(plan.goal[0], "length"))
    msg.step_goal_speed = float(units.to_si(plan.goal[1], "speed"))


STEP_FIELDS = {  # StepResult field: key of the simulator's record (SI, None = none)
    "ground_height": "ground_m",
    "goal_height": "goal_height_m",
    "goal_speed": "goal_speed_mps",
    "peak_leg_force": "peak_leg_force_N",
    "min_leg_length": "min_leg_length_m",
    "max_compression": "max_compression_m",
    "apex_height": "apex_height_m",
    "apex_speed": "apex_speed_mps",
    "apex_height_error": "apex_height_error_m",
    "apex_speed_error": "apex_speed_error_mps",
    "plan_arrival": "plan_arrival_s",
    "plan_rest_until": "plan_rest_until_s",
    "deadline": "deadline_s",
    "setpoint_jump": "setpoint_jump_m",
    "setpoint_rate_jump": "setpoint_rate_jump_mps",
    "join_duration": "join_duration_s",
    "join_peak_accel": "join_peak_accel_mps2",
}


def step_result_msg(rec, stamp_ns: int, answer=None) -> StepResult:
    """A StepResult from the simulator's record of a step (a
    tools.step_record.StepRecord, SI) and the planner's answer (a PlanStep
    response, or None)."""
    msg = StepResult(step=int(rec.step), success=bool(rec.success), reason=rec.reason)
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.ground_offset = float(rec.offset_m)
    for field, key in STEP_FIELDS.items():
        value = getattr(rec, key)
        setattr(msg, field, math.nan if value is None else float(value))
    msg.latency = float(rec.latency_s)
    msg.late = bool(rec.late)
    msg.ran_prepared = bool(rec.ran_prepared)
    msg.join_within_limit = bool(rec.join_within_limit)
    if answer is not None:
        msg.error_code, msg.planner_message = answer.error_code, answer.message
        msg.planner = answer.statistics
    return msg
