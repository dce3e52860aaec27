"""A request's messages decoded into the core's StepRequest (or the Answer
that refuses it): which start and goal it names, their headers, their values
in the core's units, the leg state and the time budget. Conversion and the
core's checks only: no state of the node is changed here."""

from __future__ import annotations

from dataclasses import dataclass, replace

from builtin_interfaces.msg import Time

from ...core.config import FALLBACKS
from ...core.methods import method_names
from ...core.requests import ErrorCode, PlanningError, StepRequest, check_apex, check_leg
from .. import convert
from .answers import Answer


@dataclass(frozen=True)
class Decoded:
    """A request the node can plan: the StepRequest (budget_s: the node's
    budget for it, PlannerSettings.budget_s) and the start apex's stamp."""

    step: StepRequest
    stamp: Time


def settings_for(request, settings):
    """The node's settings with the request's method and fallback, if given;
    ValueError for names no method or fallback has."""
    if request.method:
        if request.method not in method_names():  # registered ones too
            raise ValueError(f"method must be one of {method_names()}, got {request.method!r}")
        settings = replace(settings, config=replace(settings.config, method=request.method))
    if request.fallback:
        if request.fallback not in FALLBACKS:
            raise ValueError(f"fallback must be one of {FALLBACKS}, got {request.fallback!r}")
        settings = replace(settings, fallback=request.fallback)
    return settings


def goal_from(msg, settings) -> tuple:
    """The goal apex of a message in the core's units, checked."""
    units = settings.units
    apex = convert.apex_from_msg(msg, units, settings.apex_vz_tolerance)
    return check_apex("goal", apex, settings.config.apex_limits, units=units)


def decode(request, settings, state, goal, now_ns: int) -> Decoded | Answer:
    """The request (PlanStep's or the action's goal), its start and goal
    taken from the latest apex_state and goal messages (state, goal) where it
    names none, as a Decoded; or the Answer that refuses it."""
    start_msg = request.start[0] if request.start else state
    goal_msg = request.goal[0] if request.goal else goal
    if start_msg is None:
        return Answer("NO_STATE", "NO_STATE: no start in the request and no apex_state yet")
    if goal_msg is None:
        return Answer("NO_GOAL", "NO_GOAL: no goal in the request and no goal message yet")
    try:
        frames = settings.apex_frames
        convert.check_header("start", start_msg, stamped=True, frames=frames, now_ns=now_ns)
        convert.check_header("goal", goal_msg, stamped=False, frames=frames)
    except convert.HeaderError as exc:
        return Answer(exc.code, f"{exc.code}: {exc}")
    units, tol = settings.units, settings.apex_vz_tolerance
    try:
        apex = convert.apex_from_msg(start_msg, units, tol)
        start = check_apex("start", apex, settings.config.apex_limits, units=units)
    except (convert.MessageError, PlanningError) as exc:
        return Answer(ErrorCode.INVALID_STATE, f"INVALID_STATE: {exc}")
    try:
        goal_apex = goal_from(goal_msg, settings)
    except (convert.MessageError, PlanningError) as exc:
        return Answer(ErrorCode.INVALID_GOAL, f"INVALID_GOAL: {exc}")
    leg = None
    try:
        if settings.plan_from_leg_state:
            leg = convert.leg_from_msg(start_msg, units)
        if leg is not None:
            leg = check_leg(leg, settings.config.model)
    except (convert.MessageError, PlanningError) as exc:
        return Answer(ErrorCode.INVALID_STATE, f"INVALID_STATE: {exc}")
    budget = request.time_budget[0] if request.time_budget else None
    try:
        budget = settings.budget_s(start[0], budget, leg)
    except ValueError as exc:
        return Answer(ErrorCode.INVALID_PARAMETERS, f"INVALID_PARAMETERS: {exc}")
    frame = start_msg.header.frame_id
    return Decoded(StepRequest(start, goal_apex, leg, budget, frame), start_msg.header.stamp)
