"""What the simulator publishes and records of each step: its trace, its
result message, the step record and the run's summary file."""

import json
import math
import time

import numpy as np

from ...core.clock.handover import Join
from ...core.clock.handover import jump as handover_jump
from ...tools.step_record import StepRecord
from .. import convert


class Reporting:
    """The simulator's outputs."""

    def _publish_next_goal(self, step: int) -> None:
        """The next step's goal, as soon as this step's answer is in: the
        planner prepares the next step towards it."""
        goal = self._nondim(self.schedule.at(step + 1))
        self.pub_goal.publish(convert.apex_msg(*goal, self.units, 0))

    def _record(self, step, bump_m, goal, latency, clock="waiting") -> StepRecord:
        u, ground_here = self.units, self._ground(step)
        return StepRecord(
            step=step,
            offset_m=float(bump_m),
            latency_s=latency,
            goal_height_m=u.to_si(goal[0], "length"),
            goal_speed_mps=u.to_si(goal[1], "speed"),
            wall_time=time.time(),
            clock=clock,
            ground_stiffness=None if ground_here.rigid else ground_here.stiffness,
        )

    def _handover_record(
        self, rec, res, previous, shift, new, t_switch, join=None, dropped_at=None
    ) -> None:
        u = self.units
        in_force = new is not None and t_switch <= res.t_touchdown
        # An answer the join dropped (dropped_at: its arrival) came in time.
        came = dropped_at is not None and dropped_at <= res.t_touchdown
        rec.late = not (in_force or came)
        rec.deadline_s = _si(u, res.t_touchdown, "time")
        rec.plan_arrival_s = _si(u, t_switch, "time") if math.isfinite(t_switch) else None
        # The new plan rests at its start state until then: one in force by then
        # takes over from the held leg without a jump (readout.start_hold).
        # (A set point that never moves rests to the end of its profile and on.)
        rest = min(new.setpoint.rest_until, new.setpoint.t_end) if new is not None else None
        rec.plan_rest_until_s = _si(u, rest, "time")
        if new is not None and previous is not None and math.isfinite(t_switch):
            dr, dv = handover_jump(previous, shift, new, t_switch)
            rec.setpoint_jump_m = _si(u, dr, "length")
            rec.setpoint_rate_jump_mps = _si(u, dv, "speed")
            join = join or Join.at_once(t_switch, -dr, -dv)
            rec.join_duration_s = _si(u, join.duration, "time")
            rec.join_peak_accel_mps2 = _si(u, join.peak_accel, "accel")
            rec.join_within_limit = join.within_limit
        else:
            rec.setpoint_jump_m = rec.setpoint_rate_jump_mps = 0.0

    def _publish_trace(self, res, t_ns, x0):
        tr, u = res.trace, self.units
        if not len(tr["t"]):
            return
        dt = 1.0 / self.p("publish_rate")
        t_si = u.to_si(tr["t"], "time")
        for ts in np.arange(0.0, t_si[-1] + 1e-12, dt):
            i = min(int(np.searchsorted(t_si, ts)), len(t_si) - 1)
            stamp = t_ns + int(round(ts * 1e9))
            x, y, vx, vy = x0 + tr["x"][i], tr["y"][i], tr["vx"][i], tr["vy"][i]
            self.pub_odom.publish(convert.body_odometry(stamp, x, y, vx, vy, u))
            joint = convert.leg_joint_state(stamp, tr["r0"][i], tr["force"][i], u, self.names)
            self.pub_joints.publish(joint)
            self.pub_clock.publish(convert.clock_msg(stamp))

    def _report(self, rec, res, t_ns, answer):
        u = self.units
        rec.success, rec.reason = bool(res.success), res.reason
        rec.apex_height_m = _si(u, res.apex_height, "length")
        rec.apex_height_error_m = _si(u, res.apex_height_error, "length")
        rec.apex_speed_mps = _si(u, res.apex_speed, "speed")
        rec.apex_speed_error_mps = _si(u, res.apex_speed_error, "speed")
        rec.peak_leg_force_N = _si(u, res.peak_leg_force, "force")
        rec.min_leg_length_m = _si(u, res.min_leg_length, "length")
        rec.max_compression_m = _si(u, res.max_compression, "length")
        if answer is not None:
            s = answer.statistics
            rec.solve_time_s, rec.warm, rec.fallback = s.solve_time, s.warm_start, s.fallback
            rec.planner_latency_s = s.latency
            rec.steps_to_goal, rec.start_leg = int(s.steps_to_goal), s.start_leg
            rec.source, rec.error_code = s.source, int(answer.error_code)
            rec.prediction_height_error_m = _finite(s.prediction_height_error)
            rec.prediction_speed_error_mps = _finite(s.prediction_speed_error)
            rec.planner = answer.message
        self.results.append(rec)
        self.pub_result.publish(convert.step_result_msg(rec, t_ns, answer))
        he = rec.apex_height_error_m
        self.get_logger().info(
            f"step {rec.step:3d} ground {rec.offset_m:+.3f} m: {res.reason}"
            + (f", apex height error {he:+.2e} m" if he is not None else "")
        )

    def close(self):
        """Write the summary: the steps run so far, whatever ended the run."""
        path = self.p("summary_path")
        if path:
            steps = [rec.to_dict() for rec in self.results]
            with open(path, "w") as fh:
                run = {"exit_code": self.exit_code, "clock": self.p("clock")}
                run.update(rate_factor=self.p("rate_factor"), overruns=self.overruns)
                json.dump({**run, "steps": steps}, fh, indent=1)
        time.sleep(0.3)  # let the last messages leave


def _finite(value):
    return float(value) if math.isfinite(value) else None


def _sleep_until(wall: float) -> None:
    """Sleep until time.perf_counter() reaches wall (at once if it has)."""
    left = wall - time.perf_counter()
    if left > 0:
        time.sleep(left)


def _si(units, value, kind):
    return None if value is None or math.isnan(value) else float(units.to_si(value, kind))
