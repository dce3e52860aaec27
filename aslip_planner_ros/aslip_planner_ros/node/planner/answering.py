"""Answers: a prepared step, an interim (held) one, or a solve in the solver
process, turned into messages."""

from __future__ import annotations

import concurrent.futures
import time
from dataclasses import replace

from aslip_planner_interfaces.msg import PlanStatistics

from ...core.clock.answer_policy import Prepared
from ...core.clock.prediction import Prediction
from ...core.plan import Plan
from ...core.requests import ErrorCode, PlanningError, StepRequest
from ...process.protocol import SOLVE
from ...process.supervisor import WorkerDied
from .. import convert
from .answers import ANSWER_MARGIN_S, NO_NEXT, Answer, unbounded_s
from .decode import goal_from


class Answering:
    """Each kind of answer to a decoded request."""

    async def _answer_prepared(
        self, prep: Prepared, settings, request, stamp, budget, seq, wait_s=None, t0=None
    ):
        """The prepared plan as the answer to request (a StepRequest) when its
        prediction holds (waiting for it within the budget, or for wait_s
        where given, when it is still being solved), or None. t0: when the
        request came (perf_counter; None: now), for the latency."""
        t0 = time.perf_counter() if t0 is None else t0
        start, goal, leg = request.start, request.goal, request.leg
        tol = settings.prediction_tolerance
        if not prep.prediction.holds(start, leg, goal, tol):
            return None
        if not prep.future.done():
            if self._worker is not None:  # the robot waits for it: before the other jobs
                self._worker.promote(prep.future)
            try:
                wait = budget if budget is not None else unbounded_s(settings)
                if wait_s is not None:  # in place of the budget
                    wait = wait_s
                await self._wait_for(prep.future, wait)
            except TimeoutError:
                return None
        if prep.ready is None:
            return None
        hold = self._policy.hold_instead(settings, prep.ready[0], start, leg, tol, exclude=prep)
        if hold is not None:
            return self._answer_interim(hold, settings, request, stamp, budget, seq, t0, NO_NEXT)
        errors = prep.prediction.errors(start, leg)
        self._policy.take(prep)
        plan, setpoint, touchdown = prep.ready
        setpoint.header.stamp = touchdown.header.stamp = stamp
        latency = time.perf_counter() - t0
        stats = convert.statistics_msg(plan, latency, budget, units=settings.units)
        convert.mark_source(stats, "prepared", errors, settings.units)
        self._note(stats, latency)
        # The latched topics get the plan right after the answer has gone out.
        answered = (plan, start, prep.prediction.goal)
        policy = convert.policy_message(plan, settings.units, convert.stamp_to_ns(stamp))
        self._prepare_soon(settings, answered, seq, (setpoint, touchdown, policy))
        message = f"SUCCESS: prepared {plan.method} plan (solved a step ahead)"
        return Answer(ErrorCode.SUCCESS, message, stamp, setpoint, touchdown, stats, policy)

    def _answer_interim(self, prep, settings, request, stamp, budget, seq, t0, why: str):
        """The interim plan (source interim) as the answer to request, made at
        t0 (perf_counter), which has no plan of its own (why); the next step
        is prepared from where it ends towards the request's goal."""
        latency = time.perf_counter() - t0
        start, goal, leg = request.start, request.goal, request.leg
        self._policy.take_interim(prep)
        plan, setpoint, touchdown = prep.ready
        setpoint.header.stamp = touchdown.header.stamp = stamp
        stats = convert.statistics_msg(plan, latency, budget, units=settings.units)
        convert.mark_source(stats, "interim", prep.prediction.errors(start, leg), settings.units)
        stats.steps_to_goal = max(2, stats.steps_to_goal + 1)  # at least one more step
        self._note(stats, latency)
        answered = (plan, start, tuple(goal))
        units = settings.units
        policy = convert.policy_message(plan, units, convert.stamp_to_ns(stamp))
        publish = (setpoint, touchdown, policy)
        self._prepare_soon(settings, answered, seq, publish, stand_in=True)
        message = (
            f"SUCCESS: interim {plan.method} plan prepared a step ahead (towards apex "
            f"{units.to_si(plan.goal[0], 'length'):.3f} m, "
            f"{units.to_si(plan.goal[1], 'speed'):.3f} m/s, from the predicted apex "
            f"{stats.prediction_height_error:+.4f} m, {stats.prediction_speed_error:+.4f} m/s "
            f"off); the next step is prepared towards the goal asked for, whose own plan was "
            f"not ready: {why}"
        )
        self.get_logger().warning(message)
        return Answer(ErrorCode.SUCCESS, message, stamp, setpoint, touchdown, stats, policy)

    @staticmethod
    def _job(settings, request: StepRequest | None) -> dict:
        """A solve job for the solver process (process.child.solve's
        arguments): the request (its budget_s the solve's) and the settings."""
        job = {"config": settings.config.to_dict(), "request": request}
        job.update(library=settings.library, fallback=settings.fallback)
        job.update(learn=settings.library_learn, step_bounds=settings.step_bounds)
        # Warm starts from the latest solution serve prepared steps and re-plans;
        # a learning library wants its plans solved cold.
        job["warm_recent"] = settings.prepare_next and not settings.library_learn
        return job

    async def _solve(
        self, settings, request, stamp, budget, on_progress, goal_seq, margin=ANSWER_MARGIN_S
    ) -> Answer:
        t0 = time.perf_counter()
        start, goal = request.start, request.goal
        job = self._job(settings, replace(request, budget_s=budget))
        # The node's own bound on the answer, on the steady clock from here:
        # the budget counts in the solver process only once it starts the job.
        # margin: what the answer may come after the budget (0 where an
        # interim answer is in hand: it is answered at the budget instead).
        if budget is None:
            bound = unbounded_s(settings)
        else:
            bound = budget + margin
        try:
            future = self._worker.submit(SOLVE, job, on_progress, urgent=True)
            out = await self._wait_for(future, bound)
        except TimeoutError:
            self._abandon(future, hung=budget is None)
            why = f"no answer from the solver process within {bound:.2f} s"
            if budget is not None:
                why += f" (budget {budget:.3f} s + {ANSWER_MARGIN_S} s)"
            return Answer(ErrorCode.TIMEOUT, f"TIMEOUT: {why}", stamp)
        except WorkerDied as exc:
            return Answer(ErrorCode.INTERNAL, f"INTERNAL: {exc}; a new solver process is starting")
        latency = time.perf_counter() - t0
        if out.code == ErrorCode.CANCELED and self._shutting_down:
            out = replace(out, reason="the planner is shutting down")
        if out.plan is None:
            self._last = {"status": out.stats.get("status", ""), "latency": latency}
            stats = convert.statistics_msg(None, latency, budget, out.stats, settings.units)
            return Answer(out.code, f"{out.code}: {out.reason}", stamp, statistics=stats)
        plan = Plan.from_dict(out.plan)
        answer = self._answer_plan(plan, out, settings, stamp, latency, budget)
        hold = self._hold_instead_of(plan, settings, request, answer)
        if hold is not None:
            args = (settings, request, stamp, budget, goal_seq, t0)
            return self._answer_interim(hold, *args, NO_NEXT)
        # The latched topics get the plan right after the answer has gone out.
        publish = (answer.setpoint, answer.touchdown, answer.policy)
        self._prepare_soon(settings, (plan, start, tuple(goal)), goal_seq, publish)
        return answer

    def _hold_instead_of(self, plan, settings, request, answer) -> Prepared | None:
        """The step to answer in place of plan, solved for request, where plan
        leads to an apex with no solved step for it and a step that continues
        is held (AnswerPolicy.hold_instead); plan is then kept for a later
        apex. None: answer plan."""
        start, goal, leg = request.start, request.goal, request.leg
        if not plan.robust or plan.fallback or leg is None:
            return None
        tol = settings.prediction_tolerance
        hold = self._policy.hold_instead(settings, plan, start, leg, tol)
        if hold is not None:
            done = concurrent.futures.Future()
            done.set_result(None)
            solved = Prepared(Prediction(tuple(start), tuple(leg), tuple(goal)), hold.key, done)
            solved.ready = (plan, answer.setpoint, answer.touchdown)
            self._policy.keep(solved)
        return hold

    def _next_goal(self, goal, goal_seq: int, settings) -> tuple:
        """The goal of the step after this one: the latest goal message when one
        came after the request (the caller's next goal), else the request's."""
        if self._goal_seq != goal_seq and self._goal is not None:
            try:
                return goal_from(self._goal, settings)
            except (ValueError, convert.MessageError, PlanningError):
                pass
        return tuple(goal)

    def _answer_plan(self, plan, out, settings, stamp, latency, budget) -> Answer:
        """The answer of a plan the solver process sent (out: its reply)."""
        self._policy.planned()
        stamp_ns = convert.stamp_to_ns(stamp)
        setpoint = convert.setpoint_message(plan, settings.units, stamp_ns, settings.names)
        touchdown = convert.touchdown_message(plan, settings.units, stamp_ns, settings.names)
        policy = convert.policy_message(plan, settings.units, stamp_ns)
        stats = convert.statistics_msg(plan, latency, budget, units=settings.units)
        self._note(stats, latency)
        message = (
            f"SUCCESS: {plan.method} plan, solve {stats.solve_time:.3f} s, "
            f"{stats.iterations} iterations, {'warm' if stats.warm_start else 'cold'}"
        )
        if plan.steps_to_goal > 1:
            message += (
                f"; step 1 of {plan.steps_to_goal} towards the goal (apex "
                f"{stats.step_goal_height:.3f} m, {stats.step_goal_speed:.3f} m/s)"
            )
        if settings.config.plan_method.plans_policy and plan.policy is None and not plan.fallback:
            why = plan.solver.status if plan.solver else ""
            message += f"; no policy found ({why}): the open-loop robust plan of the same cases"
            self.get_logger().warning("no policy found: answered the open-loop robust plan")
        if plan.start_leg == "reset":
            message += "; leg reset: no plan started from the given leg state"
            self.get_logger().warning("no plan from the given leg state: planned from a free leg")
        if plan.fallback:
            why = f"{out.code}: {out.reason}"
            self.get_logger().warning(f"{why}; published a {plan.fallback} fallback plan")
            message = f"SUCCESS: {plan.fallback} fallback plan (not robust); {why}"
        return Answer(ErrorCode.SUCCESS, message, stamp, setpoint, touchdown, stats, policy)

    def _note(self, stats: PlanStatistics, latency: float) -> None:
        """The answered plan's figures for the diagnostics."""
        self._last = {
            "status": stats.solver_status,
            "latency": latency,
            "solve_time": stats.solve_time,
            "iterations": stats.iterations,
            "method": stats.method,
            "source": stats.source,
            "warm": stats.warm_start,
            "hessian": stats.hessian,
            "budget": stats.time_budget,
            "fallback": stats.fallback or "none",
            "robust": stats.robust,
            "peak_leg_force_N": stats.peak_leg_force,
            "min_leg_length_m": stats.min_leg_length,
            "max_compression_m": stats.max_compression,
            "steps_to_goal": stats.steps_to_goal,
        }

    def _abandon(self, future, hung: bool) -> None:
        """A job whose caller has had its answer: told to stop, and its process
        killed (and replaced) when hung: it still beats (a stopped or silent
        one the worker kills by itself, process.supervisor) but gave no answer within
        the bound of a call without a budget."""
        self._worker.cancel(future)
        if hung:
            self._worker.kill("no answer within the bound of a call without a budget: killed")
