"""The clocked loop: the robot's time runs on while the planner works; late
answers join the set point or are dropped, prepared steps run where no
answer came in time."""

import math
import time

from aslip_planner_interfaces.msg import PreparedStep
from aslip_planner_interfaces.srv import PlanStep

from ...core.clock.handover import handed_over, plan_join
from ...core.simulate import simulate
from .. import convert
from .parameters import (
    EXIT_FALL,
    EXIT_OK,
    EXIT_PLAN,
)
from .reporting import _sleep_until


class ClockedLoop:
    """The loop of clock 'clocked'."""

    def _run_clocked(self, apex, t_ns, x0, level, world) -> int:
        """The robot's time runs on with wall time (times rate_factor). At each
        apex the request goes out and the step starts at once on the plan in
        force (handover.handed_over); the answer takes over when it arrives.
        The first step is planned before the clock starts (the robot sets off
        with a plan). A failed or missing answer does not stop the robot."""
        u, rate = self.units, self.p("rate_factor")
        plan, shift, leg, wall_apex = None, 0.0, None, None
        since_ns = None  # apex stamp where the plan in force began (an answer's, a prepared step's)
        for step, bump_m in enumerate(self.bumps()):
            goal = self._nondim(self.schedule.at(step))
            ran = None  # the planner's prepared step, run from this apex
            late_msg = None  # one published for this apex after it, run from then
            if plan is None:  # the first step: planned while the robot stands
                t0 = time.perf_counter()
                answer, arrived = self._plan_for(apex, goal, t_ns, leg), 0.0
                latency = time.perf_counter() - t0
                wall_apex = time.perf_counter()
            else:
                # Wait no longer than the lift-off of the plan in force (on
                # this step's bump): an answer after that is of no use to it.
                # (Found before the apex: the loop's own work does not delay
                # the answer's arrival.)
                touchdown_s, liftoff_s = self._phase_s(plan, shift, apex, goal, bump_m)
                # So are the apex as the robot will report it and the
                # planner's prepared step from it, with its touchdown: after
                # the request, this thread's work (a simulation of the step)
                # would compete for the interpreter with the answer's callback,
                # which stamps the answer's arrival.
                reported = self._estimate(apex)
                seen_early = self._prepared.get(since_ns)
                ran_early = self._prepared_after(since_ns, apex, reported)
                if ran_early is not None:
                    ran_touchdown_s, _ = self._phase_s(ran_early, 0.0, apex, goal, bump_m)
                if time.perf_counter() > wall_apex:
                    # This simulator's own work (the step before, and the
                    # lift-off just found) took longer than the robot's step,
                    # on a machine it shares with the planner: the world
                    # waits for it until the request goes out, so that the
                    # planner is not charged for the simulator's time;
                    # counted, and in the summary.
                    self.overruns += 1
                    wall_apex = time.perf_counter()
                wait_until = wall_apex + liftoff_s / rate
                _sleep_until(wall_apex)
                request_at = time.perf_counter()
                future = self._request(reported, goal, t_ns, leg)
                # With no answer yet, the step the planner prepared after the
                # plan in force runs from this apex (run_prepared): its set
                # point starts at rest where the plan in force holds it.
                follows, seen = since_ns, self._prepared.get(since_ns)
                if seen is seen_early:
                    ran = ran_early
                else:  # published again between the look above and the apex
                    ran = self._prepared_after(since_ns, apex, reported)
                    if ran is not None:
                        ran_touchdown_s, _ = self._phase_s(ran, 0.0, apex, goal, bump_m)
                if ran is not None:
                    plan, shift, since_ns = ran, 0.0, t_ns
                    # The prepared step is robust from this apex through its
                    # stance: an answer after its touchdown would take over
                    # mid-stance (a set point the plan never met there), so it
                    # is dropped (the law in docs/ros.md).
                    touchdown_s = ran_touchdown_s
                    wait_until = wall_apex + touchdown_s / rate
                # A step published for this apex after it (replaced, or the
                # one answered) takes over as an answer does, until touchdown.
                late = (follows, seen, wall_apex + touchdown_s / rate)
                answer, got_at, late_msg = self._await(future, wait_until, late)
                latency = (got_at - request_at) if answer is not None else math.nan
                if got_at is not None:
                    arrived = u.from_si((got_at - wall_apex) * rate, "time")
            if self.p("goal_ahead"):
                self._publish_next_goal(step)
            until = "the prepared step's touchdown" if ran is not None else "lift-off"
            new, why = self._usable(answer, apex, goal, f"no answer before {until}")
            rec = self._record(step, bump_m, goal, latency, clock="clocked")
            if late_msg is not None:
                new = self._prepared_plan(late_msg, apex, reported)
                if new is not None:
                    ran, rec.planning_error = new, why
                    self.get_logger().warning(
                        f"step {step}: {why}; ran the step published for this apex "
                        f"{u.to_si(arrived, 'time'):.3f} s after it, from then"
                    )
            rec.ran_prepared = ran is not None
            join, dropped_at = None, None
            if new is not None and plan is not None and self.p("join_handover"):
                join = plan_join(plan, shift, new, arrived, self.model.accel_max)
                if ran is not None and ran is not new and not join.within_limit:
                    # A robust step runs (the prepared one, from this apex):
                    # it goes on rather than a join beyond the actuator's limit.
                    need = u.to_si(join.peak_accel, "accel")
                    why = (
                        f"the answer {u.to_si(arrived, 'time'):.3f} s after the apex could not "
                        f"join the running step within accel_limit (it needed {need:.0f} m/s^2)"
                    )
                    new, join, dropped_at = None, None, arrived
            if new is not None:
                t_switch = arrived
                taking = (
                    handed_over(plan, shift, new, t_switch, apex, new.goal, join) if plan else new
                )
            else:
                t_switch = math.inf
                aim = ran.goal if ran is not None else goal
                taking = handed_over(plan, shift, None, math.inf, apex, aim) if plan else None
                rec.planning_error = why
                also = "; ran the step prepared after the last one" if ran is not None else ""
                self.get_logger().warning(f"step {step}: no new plan in force: {why}{also}")
            if taking is None:  # no plan for the first step: the robot cannot set off
                return self._planning_failed(rec, t_ns, why, answer) or EXIT_PLAN
            res, offset_m, under_foot = self._land(taking, step, x0, level, bump_m)
            world += offset_m
            rec.offset_m, rec.ground_m = float(offset_m), float(world)
            self._handover_record(rec, res, plan, shift, new, t_switch, join, dropped_at)
            self._publish_trace(res, t_ns, x0)
            self._report(rec, res, t_ns, answer)
            if not res.success:
                self.get_logger().error(f"step {step}: fall ({res.reason})")
                return EXIT_FALL
            if new is not None and res.t_apex >= t_switch:  # the new plan is the one in force
                plan, shift, since_ns = new, res.t_apex, t_ns
            else:
                shift += res.t_apex
            leg = res.setpoint_at_apex if self.p("continuous_leg") else None
            apex, level = (res.apex_height, res.apex_speed), under_foot
            t_ns += int(round(u.to_si(res.t_apex, "time") * 1e9))
            x0 += res.trace["x"][-1]
            wall_apex += u.to_si(res.t_apex, "time") / rate
        return EXIT_OK

    def _phase_s(self, plan, shift, apex, goal, bump_m) -> tuple:
        """Robot seconds from the apex to the touchdown and to the lift-off of
        plan (at its time shift there) on this step's bump (6 s where it has
        none)."""
        u = self.units
        running = handed_over(plan, shift, None, math.inf, apex, goal)
        res = simulate(running, u.from_si(bump_m, "length"), self.model)
        return tuple(
            float(u.to_si(t if math.isfinite(t) else 6.0, "time"))
            for t in (res.t_touchdown, res.t_liftoff)
        )

    def _prepared_after(self, since_ns, apex, reported):
        """The planner's prepared step as a plan from apex, when run_prepared,
        it follows the answer the plan in force began at (since_ns: that
        apex's stamp) and the apex as the robot knows it (reported) is within
        its tolerances of its start; else None. Its goal: the apex it plans to."""
        if not self.p("run_prepared") or since_ns is None:
            return None
        msg = self._prepared.get(since_ns)  # None: prepared after another answer only
        if msg is None:
            return None
        return self._prepared_plan(msg, apex, reported)

    def _prepared_plan(self, msg: PreparedStep, apex, reported):
        """The prepared step msg as a plan from apex where the apex as the
        robot knows it (reported) is within its tolerances of its start; else
        None."""
        u = self.units
        dh = abs(u.to_si(reported[0], "length") - msg.start.height)
        dv = abs(u.to_si(reported[1], "speed") - msg.start.speed)
        if dh > msg.height_tolerance or dv > msg.speed_tolerance:
            self.get_logger().warning(
                f"prepared_step not run: the apex is {dh:.3f} m, {dv:.3f} m/s from its start"
            )
            return None
        goal = self._nondim((msg.goal.height, msg.goal.speed))
        plan, why = self._plan_of(msg, apex, goal)
        if plan is None:
            self.get_logger().warning(f"prepared_step not run: {why}")
        return plan

    def _estimate(self, apex) -> tuple:
        """The apex as the robot reports it: the true one (nondimensional)
        plus estimate_noise."""
        std_h, std_v = (float(v) for v in self.p("estimate_noise"))
        if std_h == 0.0 and std_v == 0.0:
            return apex
        u = self.units
        dh = self._noise.normal(0.0, u.from_si(std_h, "length"))
        dv = self._noise.normal(0.0, u.from_si(std_v, "speed"))
        return apex[0] + dh, apex[1] + dv

    def _request(self, reported, goal, t_ns, leg):
        """Send the plan request for the apex as the robot reports it; a
        Future of the answer with the wall time it came (future.arrived)."""
        goal_msg = convert.apex_msg(*goal, self.units, t_ns)
        apex_msg = convert.apex_msg(*reported, self.units, t_ns, leg=leg)
        self.pub_apex.publish(apex_msg)
        self.pub_clock.publish(convert.clock_msg(t_ns))
        future = self.client.call_async(convert.plan_request(apex_msg, goal_msg, self.p("method")))
        future.arrived = None

        def stamp(f):
            f.arrived = time.perf_counter()

        future.add_done_callback(stamp)
        return future

    def _await(self, future, until: float, late=None):
        """(answer, the wall time it came, None) once it is there, or (None,
        None, None) at wall time until (the request is then abandoned). late:
        (follows, the prepared step seen at the apex, a wall time): with
        run_prepared, a prepared step after the answer stamped follows other
        than that one, come before that time, ends the wait as (None, the
        wall time it came, the step)."""
        lost = False
        if late is not None and (not self.p("run_prepared") or late[0] is None):
            late = None
        while True:
            now = time.perf_counter()
            if future.done() and not lost:
                loss = self.p("answer_loss")
                if loss > 0.0 and self._loss.random() < loss:
                    lost = True  # lost on the way (answer_loss)
                else:
                    return future.result(), future.arrived or now, None
            if late is not None and now < late[2]:
                msg = self._prepared.get(late[0])
                if msg is not None and msg is not late[1]:
                    return None, now, msg
            elif lost:
                return None, None, None
            if now >= until:
                break
            time.sleep(0.0005)
        if not future.done():
            self.client.remove_pending_request(future)
        return None, None, None

    def _usable(self, answer, apex, goal, missing="no answer before lift-off"):
        """(plan, "") from a SUCCESS answer, its goal the apex it plans to
        (an intermediate one of a split goal: its errors are to it), else
        (None, why); missing is the why of no answer."""
        if answer is None:
            return None, missing
        if answer.error_code != PlanStep.Response.SUCCESS:
            return None, answer.message
        return self._plan_of(answer, apex, goal)

    def _plan_of(self, answer, apex, goal):
        """(plan, "") from an answer's or a prepared step's two trajectories,
        stance feedback and statistics, from apex, its goal the apex it plans
        to; (None, why) when unusable."""
        try:
            plan = convert.plan_from_messages(
                answer.setpoint,
                answer.touchdown,
                self.units,
                apex,
                goal,
                self.model.to_dict(),
                self.names,
                policy=answer.policy,
            )
        except convert.MessageError as exc:
            return None, f"unusable plan: {exc}"
        statistics = answer.statistics
        if statistics.steps_to_goal > 1:
            plan.goal = self._nondim((statistics.step_goal_height, statistics.step_goal_speed))
        return plan, ""
