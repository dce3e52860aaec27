"""Set-point and touchdown trajectories, prepared steps, odometry and joint states."""

from __future__ import annotations

import numpy as np
from aslip_planner_interfaces.msg import PreparedStep, SetpointPolicy
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ...core.model import Units
from ...core.plan import Plan, SetpointProfile, TouchdownSchedule
from .apex import apex_msg
from .names import (
    DEFAULT_NAMES,
    SAMPLE_DT,
    SAMPLE_DT_CURVED,
    TOUCHDOWN_SAMPLES,
    TrajectoryNames,
)
from .policy import policy_from_message, policy_message
from .stamps import (
    MessageError,
    duration_to_seconds,
    ns_to_stamp,
    seconds_to_duration,
    stamp_to_ns,
)
from .statistics import mark_source, statistics_msg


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


# Nondimensional time from each end of the touchdown schedule to a point
# beside it on leg_trajectory: the angle is held outside the schedule and
# curves inside, a corner no cubic through one point carries (with a point
# either side, the corner's error lasts this long: about 3 microseconds at l0 = 1 m).
CORNER_DT = 1e-5


def leg_times(plan: Plan) -> np.ndarray:
    """The set point's and the touchdown schedule's sample times on one time
    base, with a point just inside each end of the schedule (CORNER_DT); a
    pair within a microsecond is one point: times strictly increase."""
    td = touchdown_times(plan)
    corners = [td[0] + CORNER_DT, td[-1] - CORNER_DT] if len(td) > 1 else []
    t = np.unique(np.concatenate([setpoint_times(plan), td, corners]))
    keep = np.concatenate([[True], np.diff(t) > 1e-6])
    return t[keep]


def leg_trajectory_message(
    plan: Plan, units: Units, stamp_ns: int, names: TrajectoryNames = DEFAULT_NAMES
) -> JointTrajectory:
    """Both joints, set point and touchdown angle, on one time base, for a
    joint_trajectory_controller commanding the two (its default rules: every
    joint in each message, times strictly increasing, positions and
    velocities of every joint at every point, zero velocity at the end).
    Positions and velocities are exact at every point; the set point is cubic
    between its breaks and the schedule's spline between its knots, all of
    them points here, so the controller's cubic spline through them is the
    plan's. The angle's command matters in flight: it is held from the last
    touchdown time on."""
    t = leg_times(plan)
    r, v, _a = plan.setpoint.evaluate(t)
    theta = names.angle_sign * np.asarray(plan.touchdown.angle(t), float)
    dtheta = names.angle_sign * np.asarray(plan.touchdown.rate(t), float) / units.time
    msg = JointTrajectory()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.joint_names = [names.setpoint_joint, names.touchdown_joint]
    r_si, v_si = _si_list(units, r, "length"), _si_list(units, v, "speed")
    msg.points = [
        JointTrajectoryPoint(
            positions=[ri, thi], velocities=[vi, dthi], time_from_start=seconds_to_duration(ti)
        )
        for ti, ri, thi, vi, dthi in zip(
            _si_list(units, t, "time"), r_si, theta.tolist(), v_si, dtheta.tolist()
        )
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
    policy: SetpointPolicy | None = None,
) -> Plan:
    """Rebuild a core plan from the two published trajectories (the set point
    by SetpointProfile.from_samples; the accelerations are checked only),
    named and signed as names says, with its stance feedback where policy
    (a SetpointPolicy) carries one."""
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
    if policy is not None:
        plan.policy = policy_from_message(policy, units)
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
    msg.policy = policy_message(plan, units, 0)  # stamped 0: times from the apex it runs at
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
