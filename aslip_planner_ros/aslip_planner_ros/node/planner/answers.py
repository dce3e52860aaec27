"""What a request gets back (Answer) and the node's timing constants."""

from __future__ import annotations

from dataclasses import dataclass, field

from aslip_planner_interfaces.msg import PlanStatistics, SetpointPolicy
from builtin_interfaces.msg import Time
from trajectory_msgs.msg import JointTrajectory

CONFIGURE_TIMEOUT_S = 600.0  # longest warm-up (building every solver) accepted
PREPARE_DELAY_S = 0.03  # from an answer to the start of the next step's preparation
# The node answers a call with a time budget within budget + ANSWER_MARGIN_S
# whatever the solver process does: IPOPT stops at its first iteration past the
# deadline, and the answer then crosses the pipe (bench/answer_bound.py measures
# the overshoot: up to 50 ms on an idle 2-core machine, 88 ms beside two busy
# processes).
ANSWER_MARGIN_S = 0.15
# The share of a request's budget that a prepared step still being solved is
# awaited for when a solved stand-in is held (an interim answer): the rest is
# for the stand-in to reach the actuator before touchdown on a busy machine
# (answered at the budget's end, one arrived 17 ms after touchdown beside two
# busy processes, and took over mid-stance).
STAND_IN_WAIT = 0.5
# Why a held step answers in place of the plan for the request
# (AnswerPolicy.hold_instead): the robot would otherwise arrive where it has
# nothing solved to run.
NO_NEXT = (
    "the step after it, from the apex it reaches, is not solved yet: the robot holds "
    "a step it can run again until that one is"
)
# Configure and activate listen this long for the diagnostics of another live
# node of this node's name (three periods at the default diagnostics_rate)
# when the graph holds one: a node killed a moment ago stays in the graph as
# long as its DDS participant's lease (a restart must not be refused for it),
# but it publishes nothing.


@dataclass
class Answer:
    """What a request gets back, before it becomes a response or a result."""

    code: str
    message: str
    stamp: Time = field(default_factory=Time)
    setpoint: JointTrajectory = field(default_factory=JointTrajectory)
    touchdown: JointTrajectory = field(default_factory=JointTrajectory)
    statistics: PlanStatistics = field(default_factory=PlanStatistics)
    policy: SetpointPolicy = field(default_factory=SetpointPolicy)  # empty: open loop

    def fill(self, out):
        """Copy into a PlanStep response or action result (the same fields)."""
        out.error_code = getattr(type(out), self.code)  # constants live on the class
        out.message = self.message
        out.apex_stamp, out.statistics = self.stamp, self.statistics
        out.setpoint, out.touchdown, out.policy = self.setpoint, self.touchdown, self.policy
        return out


def prepared_key(settings) -> tuple:
    """What a plan depends on besides its start, leg state and goal."""
    return (
        settings.config,
        settings.units,
        settings.library,
        settings.step_bounds,
        settings.names,
    )


def unbounded_s(settings) -> float:
    """The node's bound on a call without a budget: IPOPT's wall-time limit
    per solve, for the several solves a call may run, and the warm-up of a
    replaced solver process."""
    return 6.0 * settings.config.max_wall_time + 30.0
