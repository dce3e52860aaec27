"""The simulator's record of one closed-loop step (SI units), as it writes it
to its summary file (steps.json) and reads back from there.

The simulator (node/simulator/) fills one per step; the closed-loop
runner, the bag report, the soak and the mixed-ground study read them. A
field that a kind of run does not have is None (clocked-only fields in a
waiting run, the planner's statistics when no answer came).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields


@dataclass
class StepRecord:
    step: int
    offset_m: float  # the ground under the foot minus the plan's expectation (terrain + bump)
    latency_s: float  # from the request to the answer (nan: none came)
    goal_height_m: float
    goal_speed_mps: float
    wall_time: float = 0.0  # when the answer came [s since the epoch]
    clock: str = "waiting"  # the simulator's clock (waiting | clocked)
    ground_stiffness: float | None = None  # the true ground's [m g/l0]; None = rigid
    ground_m: float | None = None  # height of the ground under the foot in the world
    success: bool = False  # the step reached its apex
    reason: str = ""  # simulate.SimResult.reason, or "planning_failed"
    planning_error: str | None = None  # why no (new) plan was in force
    # Clocked runs: whether the new plan came after touchdown, the touchdown
    # and the plan's arrival after the apex, the end of its start rest, and
    # the set point's jump where it took over (what the join took out);
    # whether, with no answer in
    # force at the apex, the step ran the planner's prepared step from there.
    late: bool | None = None
    ran_prepared: bool | None = None
    deadline_s: float | None = None
    plan_arrival_s: float | None = None
    plan_rest_until_s: float | None = None
    setpoint_jump_m: float | None = None
    setpoint_rate_jump_mps: float | None = None
    # How the set point joined the new plan's from the one followed
    # (core.clock.handover.Join): over join_duration_s (0: at once, a jump),
    # its largest acceleration there, and whether that is within the limit.
    join_duration_s: float | None = None
    join_peak_accel_mps2: float | None = None
    join_within_limit: bool | None = None
    # What the step did (simulate.SimResult, SI).
    apex_height_m: float | None = None
    apex_height_error_m: float | None = None
    apex_speed_mps: float | None = None
    apex_speed_error_mps: float | None = None
    peak_leg_force_N: float | None = None
    min_leg_length_m: float | None = None
    max_compression_m: float | None = None
    # The answer's statistics (PlanStatistics), when an answer came.
    solve_time_s: float | None = None
    # The planner node's own time on the call (PlanStatistics.latency): what
    # latency_s has beyond it is the transport and the robot's side.
    planner_latency_s: float | None = None
    warm: bool | None = None
    fallback: str | None = None
    steps_to_goal: int | None = None
    start_leg: str | None = None
    source: str | None = None
    error_code: int | None = None
    prediction_height_error_m: float | None = None
    prediction_speed_error_mps: float | None = None
    planner: str | None = None  # the answer's message

    @property
    def clocked(self) -> bool:
        return self.clock == "clocked"

    @property
    def planning_failed(self) -> bool:
        return self.reason == "planning_failed"

    @property
    def fell(self) -> bool:
        return not self.success and not self.planning_failed

    def in_rest(self) -> bool:
        """Whether a clocked step's answer was in force while the new plan's
        set point still rested at its start state (it took over without a jump)."""
        arrival, rest = self.plan_arrival_s, self.plan_rest_until_s
        return arrival is not None and rest is not None and arrival <= rest

    def to_dict(self) -> dict:
        d = asdict(self)
        # JSON has no NaN: an unknown latency is written as null.
        if isinstance(d["latency_s"], float) and not math.isfinite(d["latency_s"]):
            d["latency_s"] = None
        return d

    @classmethod
    def from_dict(cls, d: dict) -> StepRecord:
        """A record from its dict (fields it does not know, from files of
        other versions, are left out; null latency is nan)."""
        known = {f.name for f in fields(cls)}
        rec = cls(**{k: v for k, v in d.items() if k in known})
        if rec.latency_s is None:
            rec.latency_s = math.nan
        return rec


def read_steps(run: dict) -> list:
    """The StepRecords of a summary file's contents ({"steps": [...], ...})."""
    return [StepRecord.from_dict(s) for s in run.get("steps", [])]
