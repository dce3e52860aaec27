"""The plan service and the plan_step action: one request at a time, decoded,
answered from a prepared step, a held one or a solve."""

from __future__ import annotations

import time
from dataclasses import replace

from aslip_planner_interfaces.action import PlanStep as PlanStepAction
from rclpy.action import CancelResponse
from rclpy.task import Future as RclpyFuture

from ...core.clock import timing
from ...core.clock.answer_policy import INTERIM_CODES, budget_left
from ...core.requests import ErrorCode
from .. import convert
from ..params import planner_settings
from .answers import ANSWER_MARGIN_S, STAND_IN_WAIT, Answer, prepared_key
from .decode import decode, settings_for


class Serving:
    """The request handlers and the choice of what answers a request."""

    async def _on_plan(self, request, response):
        answer = await self._serve(request)
        return answer.fill(response)

    def _on_cancel(self, goal_handle):
        if goal_handle is self._running_goal and self._worker is not None:
            self._worker.cancel_all()
        return CancelResponse.ACCEPT

    async def _execute(self, goal_handle):
        def feedback(progress):  # a process.protocol.SolveProgress
            goal_handle.publish_feedback(convert.feedback_msg(progress))

        answer = await self._serve(goal_handle.request, feedback, goal_handle)
        if goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif answer.code == ErrorCode.SUCCESS:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return answer.fill(PlanStepAction.Result())

    async def _serve(self, request, on_progress=None, goal_handle=None) -> Answer:
        """Answer one request; never raises (the node outlives any failure)."""
        if self._shutting_down:
            return self._count(Answer(ErrorCode.INACTIVE, "INACTIVE: the planner is shutting down"))
        if not self._active or self._worker is None:
            return self._count(Answer(ErrorCode.INACTIVE, "INACTIVE: the planner is not active"))
        if not self._busy.acquire(blocking=False):
            return self._count(Answer(ErrorCode.BUSY, "BUSY: a plan is being solved"))
        self._running_goal = goal_handle
        try:
            answer = await self._plan(request, on_progress)
        except Exception as exc:
            answer = Answer(ErrorCode.INTERNAL, f"INTERNAL: {type(exc).__name__}: {exc}")
        finally:
            self._running_goal = None
            self._busy.release()
        return self._count(answer)

    def _count(self, answer: Answer) -> Answer:
        stats = answer.statistics
        self._health.note(answer.code, bool(stats is not None and stats.fallback))
        if answer.code != ErrorCode.SUCCESS:
            self.get_logger().warning(answer.message)

        async def publish():  # once the answer has gone out
            self._publish_diagnostics()

        if self.executor is not None:
            self.executor.create_task(publish)
        return answer

    async def _plan(self, request, on_progress) -> Answer:
        try:
            settings = settings_for(request, self._settings or planner_settings(self))
        except ValueError as exc:
            return Answer(ErrorCode.INVALID_PARAMETERS, f"INVALID_PARAMETERS: {exc}")
        now_ns = self.get_clock().now().nanoseconds
        decoded = decode(request, settings, self._state, self._goal, now_ns)
        if isinstance(decoded, Answer):
            return decoded
        request, stamp = decoded.step, decoded.stamp
        start, goal, leg, budget = request.start, request.goal, request.leg, request.budget_s
        self._frame = request.frame
        seq = self._goal_seq
        tol = settings.prediction_tolerance
        prep = self._policy.candidate(start, leg, goal, tol, settings)
        source, errors, spent = "planned", None, False
        t_request = time.perf_counter()
        if prep is not None:
            if prep.key == prepared_key(settings):
                # With a stand-in held (a solved step from this apex), a step
                # still being solved is awaited for part of the budget only:
                # the stand-in answered at the budget's end would reach the
                # actuator about at touchdown, or after it.
                wait_s = None
                if budget is not None and not prep.future.done():
                    if self._policy.interim_for(settings, start, leg, tol) is not None:
                        wait_s = STAND_IN_WAIT * budget
                answer = await self._answer_prepared(
                    prep, settings, request, stamp, budget, seq, wait_s
                )
                if answer is not None:
                    return answer
                waited = time.perf_counter() - t_request
                asked = budget
                budget, spent = budget_left(budget, waited, timing.MIN_DEADLINE_S)
                unsolved = not prep.future.done()
                if spent and unsolved and wait_s is None and settings.fallback == "none":
                    # Nothing stands in and the wait took the budget: the step
                    # being solved for this apex is nearer its answer than a
                    # new solve (which would start behind it, with no time
                    # left), so it keeps the answer's margin, the bound of a
                    # solve; past that, nothing is held.
                    margin = max(ANSWER_MARGIN_S - (waited - asked), 0.0)
                    answer = await self._answer_prepared(
                        prep, settings, request, stamp, asked, seq, margin, t_request
                    )
                    if answer is not None:
                        return answer
                    self._policy.branch(settings, start, leg, tol, goal)
                    why = "the step prepared for this apex was not solved within the budget"
                    return Answer(
                        ErrorCode.TIMEOUT,
                        f"TIMEOUT: {why} ({asked:.3f} s + {ANSWER_MARGIN_S} s), and no "
                        "solved step stands in",
                        stamp,
                    )
                spent = spent or (wait_s is not None and unsolved)
            errors = prep.prediction.errors(start, leg)
            source = "replanned"
        interim = self._policy.branch(settings, start, leg, tol, goal)
        args = (settings, request, stamp, budget, seq, t_request)
        if interim is not None and spent:  # the wait for the prepared step took the budget
            return self._answer_interim(interim, *args, "the step prepared was not ready in time")
        # A robust step prepared a step ahead comes before any stand-in: the
        # request's own solve is asked for no fallback where one is held.
        solving, margin, solve_budget = settings, ANSWER_MARGIN_S, budget
        if interim is not None:  # answered within the budget, not the budget's margin later
            solving, margin = replace(settings, fallback="none"), 0.0
            if budget is not None:  # and early enough to be in force by touchdown
                solve_budget = max(STAND_IN_WAIT * budget, timing.MIN_DEADLINE_S)
        answer = await self._solve(solving, request, stamp, solve_budget, on_progress, seq, margin)
        if interim is not None and answer.code in INTERIM_CODES:
            return self._answer_interim(interim, *args, answer.message)
        if answer.statistics.source != "interim":
            convert.mark_source(answer.statistics, source, errors, settings.units)
        self._last["source"] = answer.statistics.source
        return answer

    async def _wait_for(self, future, timeout_s: float):
        """Await a worker future without blocking the executor; TimeoutError
        after timeout_s."""
        done = RclpyFuture(executor=self.executor)

        def finish(*_):  # from the worker's thread, or the timer below
            if not done.done():
                done.set_result(None)
            self.executor.wake()

        future.add_done_callback(finish)
        timer = self.create_timer(timeout_s, finish, clock=self._steady)
        try:
            await done
        finally:
            self.destroy_timer(timer)
        if not future.done():
            raise TimeoutError()
        return future.result()
