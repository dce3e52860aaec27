"""Messages <-> core data: every message the nodes build or read is made here.
SI on the wire, nondimensional in the core.

Frames: an ApexState's height is above the ground the robot expects next, its
speed the forward speed. Time of a plan runs from header.stamp of the apex
state it was planned from.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from aslip_planner_interfaces.action import PlanStep as PlanStepAction
from aslip_planner_interfaces.msg import (
    ApexState,
    PlanFeedback,
    PlanStatistics,
    PreparedStep,
    StepResult,
)
from aslip_planner_interfaces.srv import PlanStep
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ..core.model import Units
from ..core.plan import Plan, SetpointProfile, TouchdownSchedule
from ..core.requests import ErrorCode

SETPOINT_JOINT = "leg_setpoint"  # the default joint names (parameters setpoint_joint,
TOUCHDOWN_JOINT = "leg_touchdown_angle"  # touchdown_joint)
# Touchdown angle conventions (parameter touchdown_angle_convention): the
# core's angle is the leg's from the vertical, positive with the foot ahead of
# the body; REP 103's positive rotation about y (x forward, z up) swings the
# foot back, so "rep103" publishes the angle negated.
ANGLE_CONVENTIONS = {"foot_ahead": 1.0, "rep103": -1.0}
# Nondimensional spacing of the published set-point samples, besides every
# break of the acceleration (a spline through positions and velocities then
# carries a piecewise-linear acceleration exactly). Message size is answer
# latency: deserialising a PlanStep response took 4.1 ms with 0.01 and 201
# touchdown samples, 1.9 ms with 0.04 and 101 (the same apex errors over 11
# offsets on 4 wide pairs, replayed from the messages).
SAMPLE_DT = 0.04
# A smoother-than-linear acceleration is carried by linear pieces: sample finer.
SAMPLE_DT_CURVED = 0.002
# Of the interpolated schedule, linear between them: with 101 a replay's apex errors
# moved by up to 3e-6 from the plan's, with 151 by less than 1e-6.
TOUCHDOWN_SAMPLES = 151


@dataclass(frozen=True)
class TrajectoryNames:
    """The joint names of the two published trajectories and the sign of the
    touchdown angle on them (ANGLE_CONVENTIONS)."""

    setpoint_joint: str = SETPOINT_JOINT
    touchdown_joint: str = TOUCHDOWN_JOINT
    angle_convention: str = "foot_ahead"

    def validate(self) -> None:
        joints = {"setpoint_joint": self.setpoint_joint, "touchdown_joint": self.touchdown_joint}
        for field, name in joints.items():
            if not name or name != name.strip():
                raise ValueError(f"{field} must be a name without spaces at its ends, got {name!r}")
        if self.setpoint_joint == self.touchdown_joint:
            raise ValueError(f"the two joints must differ, both are {self.setpoint_joint!r}")
        if self.angle_convention not in ANGLE_CONVENTIONS:
            raise ValueError(
                f"touchdown_angle_convention must be one of {tuple(ANGLE_CONVENTIONS)}, "
                f"got {self.angle_convention!r}"
            )

    @property
    def angle_sign(self) -> float:
        return ANGLE_CONVENTIONS[self.angle_convention]


DEFAULT_NAMES = TrajectoryNames()


class MessageError(ValueError):
    """A message that does not hold what the interface says."""


def stamp_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Time:
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def seconds_to_duration(t: float) -> Duration:
    ns = int(round(t * 1e9))
    return Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def duration_to_seconds(d: Duration) -> float:
    return d.sec + d.nanosec * 1e-9


# The frames an ApexState may name by default ('' = none given): a world-fixed
# frame, map or odom (REP 105: odom is where a robot's continuous state
# estimate lives); the planner node's parameter apex_frames sets them.
APEX_FRAMES = ("map", "odom", "")
# A start apex may be stamped at most this far ahead of the node's clock: an
# apex the controller predicts a moment before it happens, not one from another
# clock (a plan's time origin years ahead would hold the leg until then).
STAMP_AHEAD_S = 2.0


class HeaderError(MessageError):
    """A header that does not say what the interface needs; code is the ErrorCode."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code


def check_header(
    name: str, msg: ApexState, stamped: bool, frames=APEX_FRAMES, now_ns: int = 0
) -> None:
    """The frame must be one of frames and a stamp normalised (sec >= 0,
    nanosec < 1e9); with stamped, the stamp must be set (it is the plan's
    time origin: 0 would publish a plan from 1970) and, where the node's clock
    now_ns is set (0: sim time before the first /clock, not judged), at most
    STAMP_AHEAD_S ahead of it."""
    if msg.header.frame_id not in frames:
        raise HeaderError(
            ErrorCode.INVALID_FRAME,
            f"{name} is in frame {msg.header.frame_id!r}; the planner takes "
            + ", ".join(repr(f) for f in frames),
        )
    stamp = msg.header.stamp
    if stamp.sec < 0 or stamp.nanosec >= 1_000_000_000:
        why = f"{name} has header stamp ({stamp.sec}, {stamp.nanosec}): negative or nanosec >= 1e9"
        raise HeaderError(ErrorCode.INVALID_STAMP, why)
    if not stamped:
        return
    stamp_ns = stamp_to_ns(stamp)
    if stamp_ns == 0:
        why = f"{name} has header stamp 0; stamp it with the apex time"
        raise HeaderError(ErrorCode.INVALID_STAMP, why)
    ahead = (stamp_ns - now_ns) * 1e-9
    if now_ns > 0 and ahead > STAMP_AHEAD_S:
        why = (
            f"{name} is stamped {ahead:.3f} s ahead of the node's clock (at most "
            f"{STAMP_AHEAD_S:g} s); stamp it with the apex time on the node's clock"
        )
        raise HeaderError(ErrorCode.INVALID_STAMP, why)


def apex_from_msg(msg: ApexState, units: Units, vz_tolerance: float) -> tuple:
    """(height, speed) nondimensional from an ApexState; MessageError if not an apex."""
    z, vx, vz = msg.height, msg.speed, msg.vertical_speed
    if not all(math.isfinite(v) for v in (z, vx, vz)):
        raise MessageError(f"non-finite value (height={z}, speed={vx}, vertical_speed={vz})")
    if abs(vz) > vz_tolerance:
        raise MessageError(f"not an apex: vertical speed {vz:g} m/s (tolerance {vz_tolerance:g})")
    return units.from_si(z, "length"), units.from_si(vx, "speed")


def leg_from_msg(msg: ApexState, units: Units):
    """(r0, r0') nondimensional of an ApexState, or None when it carries none
    (both fields NaN: the planner then chooses the leg state); MessageError
    for half a leg state (one NaN): a set point without its rate is not the
    leg's state, and planning as if none were given would drop it unsaid."""
    r0, dr0 = msg.leg_setpoint, msg.leg_setpoint_rate
    if math.isnan(r0) and math.isnan(dr0):
        return None
    if math.isnan(r0) or math.isnan(dr0):
        raise MessageError(
            f"half a leg state (leg_setpoint={r0}, leg_setpoint_rate={dr0}): give both, "
            "or NaN in both for none"
        )
    return units.from_si(r0, "length"), units.from_si(dr0, "speed")


def apex_msg(height, speed, units: Units, stamp_ns: int, frame="map", leg=None) -> ApexState:
    """An ApexState from a nondimensional apex; leg = (r0, r0') nondimensional or None."""
    msg = ApexState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame
    msg.height = float(units.to_si(height, "length"))
    msg.speed = float(units.to_si(speed, "speed"))
    r0, dr0 = leg if leg is not None else (math.nan, math.nan)
    msg.leg_setpoint = float(units.to_si(r0, "length"))
    msg.leg_setpoint_rate = float(units.to_si(dr0, "speed"))
    return msg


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


def body_odometry(stamp_ns: int, x, y, vx, vy, units: Units) -> Odometry:
    """The simulated body in frame odom (x forward, z up), SI."""
    odom = Odometry()
    odom.header.stamp = ns_to_stamp(stamp_ns)
    odom.header.frame_id, odom.child_frame_id = "odom", "base_link"
    odom.pose.pose.position.x = float(units.to_si(x, "length"))
    odom.pose.pose.position.z = float(units.to_si(y, "length"))
    odom.pose.pose.orientation.w = 1.0
    odom.twist.twist.linear.x = float(units.to_si(vx, "speed"))
    odom.twist.twist.linear.z = float(units.to_si(vy, "speed"))
    return odom


def leg_joint_state(
    stamp_ns: int, r0, force, units: Units, names: TrajectoryNames = DEFAULT_NAMES
) -> JointState:
    js = JointState(name=[names.setpoint_joint])
    js.header.stamp = ns_to_stamp(stamp_ns)
    js.position = [float(units.to_si(r0, "length"))]
    js.effort = [float(units.to_si(force, "force"))]
    return js


def setpoint_times(plan: Plan) -> np.ndarray:
    """Sample times: a fixed grid plus every break of the acceleration, so a
    piecewise-linear acceleration is carried exactly."""
    t_end = max([c.duration for c in plan.cases] + [plan.setpoint.t_end])
    breaks = np.asarray(plan.setpoint.breaks)
    breaks = np.append(breaks[breaks <= t_end], t_end)
    linear = len(plan.setpoint.accel_coeffs) <= 2
    grid = np.arange(0.0, t_end, SAMPLE_DT if linear else SAMPLE_DT_CURVED)
    # Grid samples that would land within a microsecond of a break (the same
    # nanosecond stamp, or nearly) give way to the break.
    near = np.min(np.abs(grid[:, None] - breaks[None, :]), axis=1) < 1e-6
    return np.unique(np.concatenate([grid[~near], breaks]))


def setpoint_message(
    plan: Plan, units: Units, stamp_ns: int, names: TrajectoryNames = DEFAULT_NAMES
) -> JointTrajectory:
    t = setpoint_times(plan)
    r, v, a = plan.setpoint.evaluate(t)
    msg = JointTrajectory()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.joint_names = [names.setpoint_joint]
    # Scaled as arrays, then as Python floats: the answer's own path (per-point
    # conversion took 2.4 ms of a 100-point message).
    columns = (
        _si_list(units, t, "time"),
        _si_list(units, r, "length"),
        _si_list(units, v, "speed"),
        _si_list(units, a, "accel"),
    )
    msg.points = [
        JointTrajectoryPoint(
            positions=[ri],
            velocities=[vi],
            accelerations=[ai],
            time_from_start=seconds_to_duration(ti),
        )
        for ti, ri, vi, ai in zip(*columns)
    ]
    return msg


def _si_list(units: Units, values, kind: str) -> list:
    return units.to_si(np.asarray(values, float), kind).tolist()


def touchdown_times(plan: Plan) -> np.ndarray:
    td = plan.touchdown
    if td.interpolation == "linear":  # carried exactly by its own samples
        return np.asarray(td.times)
    lo, hi = td.times[0], td.times[-1]
    return np.unique(np.concatenate([np.linspace(lo, hi, TOUCHDOWN_SAMPLES), td.times]))


def touchdown_message(
    plan: Plan, units: Units, stamp_ns: int, names: TrajectoryNames = DEFAULT_NAMES
) -> JointTrajectory:
    t = touchdown_times(plan)
    msg = JointTrajectory()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.joint_names = [names.touchdown_joint]
    angles = (names.angle_sign * np.asarray(plan.touchdown.angle(t), float)).tolist()
    msg.points = [
        JointTrajectoryPoint(positions=[th], time_from_start=seconds_to_duration(ti))
        for ti, th in zip(_si_list(units, t, "time"), angles)
    ]
    return msg


def _column(msg: JointTrajectory, joint: str, field: str) -> np.ndarray:
    if list(msg.joint_names) != [joint]:
        raise MessageError(f"expected joint_names [{joint!r}], got {list(msg.joint_names)}")
    if len(msg.points) < 2:
        raise MessageError("a trajectory needs at least two points")
    values = []
    for p in msg.points:
        seq = getattr(p, field)
        if len(seq) != 1:
            raise MessageError(f"each point needs exactly one {field[:-1]}")
        values.append(seq[0])
    return np.asarray(values, float)


def plan_from_messages(
    setpoint: JointTrajectory,
    touchdown: JointTrajectory,
    units: Units,
    start,
    goal,
    model: dict | None = None,
    names: TrajectoryNames = DEFAULT_NAMES,
) -> Plan:
    """Rebuild a core plan from the two published trajectories (the set point
    by SetpointProfile.from_samples; the accelerations are checked only),
    named and signed as names says."""
    t = np.array([duration_to_seconds(p.time_from_start) for p in setpoint.points])
    t = units.from_si(t, "time")
    acc = units.from_si(_column(setpoint, names.setpoint_joint, "accelerations"), "accel")
    r0 = units.from_si(_column(setpoint, names.setpoint_joint, "positions"), "length")
    dr0 = units.from_si(_column(setpoint, names.setpoint_joint, "velocities"), "speed")
    if np.any(np.diff(t) <= 0) or not np.all(np.isfinite(np.concatenate([acc, r0, dr0]))):
        raise MessageError("set-point samples must be finite with increasing times")
    sp = SetpointProfile.from_samples(t, r0, dr0)
    td_t = units.from_si(
        np.array([duration_to_seconds(p.time_from_start) for p in touchdown.points]), "time"
    )
    angles = names.angle_sign * _column(touchdown, names.touchdown_joint, "positions")
    td = TouchdownSchedule(td_t.tolist(), angles.tolist())
    plan = Plan("from_messages", tuple(start), tuple(goal), sp, td, config={"model": model or {}})
    plan.check()
    return plan


def prepared_step_msg(
    prediction, plan: Plan, setpoint, touchdown, follows: Time, frame: str, units: Units, tol
) -> PreparedStep:
    """The step prepared after the answer stamped follows (a
    core.clock.prediction.Prediction and its solved plan, with the plan's two
    trajectories as built for an answer), to be run from an apex within tol
    (a Tolerance, nondimensional) of its start: header.stamp is the predicted
    time of its apex (follows + the nominal case's step), its times run from
    there."""
    msg = PreparedStep(follows=follows, setpoint=setpoint, touchdown=touchdown)
    msg.height_tolerance = float(units.to_si(tol.height, "length"))
    msg.speed_tolerance = float(units.to_si(tol.speed, "speed"))
    step_s = float(units.to_si(plan.nominal.duration, "time")) if plan.cases else 0.0
    msg.header.stamp = ns_to_stamp(stamp_to_ns(follows) + int(round(step_s * 1e9)))
    msg.header.frame_id = frame
    msg.start = apex_msg(*prediction.start, units, 0, frame, leg=prediction.leg)
    msg.start.header.stamp = msg.header.stamp
    msg.goal = apex_msg(*prediction.goal, units, 0, frame)
    stats = statistics_msg(plan, 0.0, None, units=units)
    msg.statistics = mark_source(stats, "prepared", (), units)
    return msg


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


def diagnostics_msg(stamp: Time, statuses: list) -> DiagnosticArray:
    msg = DiagnosticArray(status=statuses)
    msg.header.stamp = stamp
    return msg


def key_values(d: dict) -> list:
    return [KeyValue(key=str(k), value=str(v)) for k, v in d.items()]


def status(
    name: str, level: int, message: str, values: dict, hardware_id="aslip"
) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=bytes([level]) if isinstance(level, int) else level,
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=key_values(values),
    )
