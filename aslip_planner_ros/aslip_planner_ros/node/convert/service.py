"""The clock, the plan request and the action's feedback."""

from __future__ import annotations

import dataclasses

from aslip_planner_interfaces.action import PlanStep as PlanStepAction
from aslip_planner_interfaces.msg import (
    ApexState,
    PlanFeedback,
)
from aslip_planner_interfaces.srv import PlanStep
from rosgraph_msgs.msg import Clock

from .stamps import (
    ns_to_stamp,
)


def clock_msg(stamp_ns: int) -> Clock:
    return Clock(clock=ns_to_stamp(stamp_ns))


def plan_request(start: ApexState, goal: ApexState, method: str = "") -> PlanStep.Request:
    """A PlanStep request that names its start and goal (the other fields: the
    planner's parameters)."""
    return PlanStep.Request(start=[start], goal=[goal], method=method)


def feedback_msg(progress) -> PlanStepAction.Feedback:
    """Action feedback from the solver process's progress (a
    process.protocol.SolveProgress: PlanFeedback's fields)."""
    return PlanStepAction.Feedback(progress=PlanFeedback(**dataclasses.asdict(progress)))
