"""The waiting loop: each apex asks for a plan and waits for it (the robot's
time stands still while the planner works)."""

import time

from aslip_planner_interfaces.srv import PlanStep

from ...core.simulate import simulate
from ...world import terrain
from .. import convert
from .parameters import (
    BUSY_RETRIES,
    EXIT_FALL,
    EXIT_OK,
    EXIT_PLAN,
)


class WaitingLoop:
    """The loop of clock 'waiting'."""

    def _run(self) -> int:
        if not self.client.wait_for_service(timeout_sec=self.p("service_timeout")):
            self.get_logger().error("plan service not available")
            return EXIT_PLAN
        if not self._wait_for_subscribers():
            return EXIT_PLAN
        u = self.units
        apex = self._apex_param("start")
        t_ns, x0, leg = 1_000_000_000, 0.0, None
        # The terrain's height under the last foothold, and that foothold's
        # height in the world (the terrain plus the bumps so far) [m].
        level = world = self.terrain.at(0.0)
        if self.p("clock") == "clocked":
            return self._run_clocked(apex, t_ns, x0, level, world)
        for step, bump_m in enumerate(self.bumps()):
            goal = self._nondim(self.schedule.at(step))
            out = self._step(step, apex, goal, t_ns, x0, (level, world, bump_m), leg)
            if out is None:
                return EXIT_PLAN
            res, plan, level, world = out
            if not res.success:
                self.get_logger().error(f"step {step}: fall ({res.reason})")
                return EXIT_FALL
            apex = (res.apex_height, res.apex_speed)
            if self.p("continuous_leg"):  # the actuator goes on from where it is
                leg = res.setpoint_at_apex
            t_ns += int(round(u.to_si(res.t_apex, "time") * 1e9))
            x0 += res.trace["x"][-1]
        return EXIT_OK

    def _land(self, plan, step, x0, level, bump_m):
        """Run the step of plan on the terrain: (result, offset [m], height under the foot [m])."""
        u, ground_here = self.units, self._ground(step)

        def run_at(offset_m):
            r = simulate(plan, u.from_si(offset_m, "length"), self.model, ground=ground_here)
            return r, u.to_si(r.foot_x, "length")

        return terrain.land(self.terrain, run_at, u.to_si(x0, "length"), level, bump_m)

    def _wait_for_subscribers(self) -> bool:
        # apex_state is volatile: a recorder that is not matched yet misses step 0.
        deadline = time.monotonic() + self.p("service_timeout")
        while self.pub_apex.get_subscription_count() < self.p("min_subscribers"):
            if time.monotonic() > deadline:
                self.get_logger().error("apex_state has too few subscribers")
                return False
            time.sleep(0.05)
        return True

    def _step(self, step, apex, goal, t_ns, x0, ground, leg):
        """Plan and run one step: (result, plan, terrain height and world height
        of the new foothold [m]), or None."""
        t0 = time.perf_counter()
        answer = self._plan_for(apex, goal, t_ns, leg)
        latency = time.perf_counter() - t0
        u = self.units
        level, world, bump_m = ground
        rec = self._record(step, bump_m, goal, latency)
        plan, why = self._usable(answer, apex, goal, "no answer from the plan service")
        if plan is None:
            return self._planning_failed(rec, t_ns, why, answer)

        ground_here = self._ground(step)

        def run_at(offset_m):
            r = simulate(plan, u.from_si(offset_m, "length"), self.model, ground=ground_here)
            return r, u.to_si(r.foot_x, "length")

        x0_m = u.to_si(x0, "length")
        res, offset_m, under_foot = terrain.land(self.terrain, run_at, x0_m, level, bump_m)
        world += offset_m
        rec.offset_m, rec.ground_m = float(offset_m), float(world)
        self._publish_trace(res, t_ns, x0)
        self._report(rec, res, t_ns, answer)
        return res, plan, under_foot, world

    def _planning_failed(self, rec, t_ns, why, answer):
        self.get_logger().error(f"step {rec.step}: planning failed: {why}")
        rec.success, rec.reason, rec.planning_error = False, "planning_failed", why
        self.results.append(rec)
        self.pub_result.publish(convert.step_result_msg(rec, t_ns, answer))
        return None

    def _plan_for(self, apex, goal, t_ns, leg=None):
        """The planner's answer for this apex (with the actuator's leg state)
        and goal, both in the request, so the answer cannot belong to another apex."""
        goal_msg = convert.apex_msg(*goal, self.units, t_ns)
        apex_msg = convert.apex_msg(*self._estimate(apex), self.units, t_ns, leg=leg)
        self.pub_goal.publish(goal_msg)
        self.pub_apex.publish(apex_msg)
        self.pub_clock.publish(convert.clock_msg(t_ns))
        return self._call(convert.plan_request(apex_msg, goal_msg, self.p("method")))

    def _call(self, request):
        """Call until there is an answer that is not BUSY or INACTIVE, or
        plan_timeout passes (then None). A call with no answer after
        reask_after is asked again, the earlier ones kept: the first answer
        of any is taken (a BUSY one only when no earlier call is pending).
        A planner that becomes active while the call is pending (it
        restarted: the call died with the old one) is asked again at once;
        BUSY is asked again after a pause; INACTIVE waits for the planner's
        next activation."""
        deadline = time.monotonic() + self.p("plan_timeout")
        reask = self.p("reask_after")
        busy, pending = 0, []
        try:
            while time.monotonic() < deadline:
                seen = self._activations
                pending.append(self.client.call_async(request))
                asked = time.monotonic()
                answer = self._first_answer(pending, seen, asked, deadline)
                if answer is None:
                    if self._activations != seen:
                        self._forget(pending)
                        why = "planner (re)activated during the call: asking again"
                        self.get_logger().warning(why)
                    elif time.monotonic() < deadline:
                        why = (
                            f"no answer after {reask:.1f} s: asking again (the first answer counts)"
                        )
                        self.get_logger().warning(why)
                    continue
                self._forget(pending)
                if answer.error_code == PlanStep.Response.BUSY and busy < BUSY_RETRIES:
                    busy += 1
                    time.sleep(0.1 * busy)
                elif answer.error_code == PlanStep.Response.INACTIVE:
                    self.get_logger().warning(f"{answer.message}; waiting for it to become active")
                    while self._activations == seen and time.monotonic() < deadline:
                        time.sleep(0.05)
                else:
                    return answer
            return None
        finally:
            self._forget(pending)

    def _first_answer(self, pending: list, seen: int, asked: float, deadline: float):
        """The first answer among the pending calls (removed from the list),
        or None when the deadline or reask_after (from asked) passes, or the
        planner is activated again (activations no longer seen), first."""
        while True:
            for future in [f for f in pending if f.done()]:
                pending.remove(future)
                answer = future.result()
                if answer.error_code != PlanStep.Response.BUSY or not pending:
                    return answer  # a BUSY while an earlier call is solved is its own
            now = time.monotonic()
            if self._activations != seen or now >= deadline or now - asked >= self.p("reask_after"):
                return None
            time.sleep(0.02)

    def _forget(self, pending: list) -> None:
        for future in pending:
            self.client.remove_pending_request(future)
        pending.clear()
