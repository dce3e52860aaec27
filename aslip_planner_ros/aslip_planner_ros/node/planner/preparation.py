"""Steps prepared a step ahead: the inputs that start them, their solves in the
solver process, and the prepared_step topic."""

from __future__ import annotations

from aslip_planner_interfaces.msg import ApexState
from builtin_interfaces.msg import Time

from ...core.clock.answer_policy import Prepared, interim_tolerance
from ...core.clock.prediction import Prediction, next_apex, runs_off_start
from ...core.plan import Plan
from ...core.requests import PlanningError, StepRequest
from ...process.protocol import SOLVE
from ...process.supervisor import WorkerDied
from .. import convert
from .answers import PREPARE_DELAY_S
from .decode import goal_from


class Preparation:
    """The chain of prepared steps (core.clock.answer_policy) as the node runs it."""

    def _on_state(self, msg: ApexState):
        self._state = msg

    def _on_goal(self, msg: ApexState):
        """A new goal invalidates the step prepared towards another one: it is
        prepared again (after the answer, when a request is being served), the
        solved one kept on stand-by as the interim answer (_interim_for)."""
        self._goal = msg
        self._goal_seq += 1
        if not self._policy.chain or self._busy.locked() or not self._active:
            return
        settings = self._settings
        if settings is None:
            return
        try:
            goal = goal_from(msg, settings)
        except (ValueError, convert.MessageError, PlanningError):
            return  # a request with this goal is answered INVALID_GOAL
        self._policy.goal_changed(settings, goal)

    def _submit_job(self, settings, prediction: Prediction):
        """Start solving the step prediction describes in the solver process
        (the policy's submit): its future, or None where nothing is prepared."""
        if not settings.prepare_next or not settings.plan_from_leg_state:
            return None
        if self._worker is None or not self._active or self._shutting_down:
            return None
        job = self._job(settings, StepRequest(prediction.start, prediction.goal, prediction.leg))
        job["factorise"] = job["warm_recent"]  # spare time: the chord steps' matrix
        try:
            return self._worker.submit(SOLVE, job)
        except WorkerDied:
            return None

    def _cancel_job(self, future) -> None:
        if self._worker is not None:
            self._worker.cancel(future)

    def _extend(self, settings) -> None:
        """Prepare the step after the last one prepared, up to prepare_ahead
        steps (AnswerPolicy.extend). Not while a request is served: its solve
        would wait behind this one."""
        if not self._busy.locked():
            self._policy.extend(settings, settings.prepare_ahead, settings.prediction_tolerance)

    def _prepare_soon(self, settings, answered, goal_seq: int, publish=(), stand_in=False) -> None:
        """Publish the messages publish on the latched topics and _prepare the
        step after answered = (plan, the apex it answered, its goal), once the
        answer in hand has been sent (an executor task runs after the callback
        that created it): the caller waits for neither. The step is prepared
        towards the latest goal message if one came after goal_seq; a step
        already prepared for it (prepare_ahead) is kept when it starts where
        the plan, run from the apex it answered, predicts it. After a
        stand-in answer (stand_in: an interim one), the step that holds its
        goal is solved first where nothing solved starts there."""

        before = self._follows

        async def publish_now():
            self._pub_setpoint.publish(publish[0])
            self._pub_touchdown.publish(publish[1])
            self._pub_policy.publish(publish[2])
            self._publish_views(settings, answered[0], publish[0].header.stamp)
            if before is not None:
                self._publish_answered(settings, answered[0], answered[1], before)

        policy = self._policy
        answer_no = policy.answered()
        if publish:
            self._follows = (publish[0].header.stamp, self._frame)

        def stale() -> bool:  # a request is served, or another plan was answered since
            return self._busy.locked() or policy.answers != answer_no

        def prepare_now():
            self.destroy_timer(timer)
            if stale() or not (settings.prepare_next and settings.plan_from_leg_state):
                return
            plan, apex, goal = answered
            goal = self._next_goal(goal, goal_seq, settings)
            if not runs_off_start(plan, apex):
                chain_up(plan, goal, plan.goal)
                return
            # Where the plan runs to from an apex off its start (an interim
            # answer's) is a simulation of 0.2-0.5 s: in a thread of its own,
            # so that the executor takes a request meanwhile at once (it had
            # waited up to 0.67 s behind it, and the next step's solve too).
            work = self._predicting.submit(next_apex, plan, apex)

            def done(f):  # in the prediction's thread
                executor = self.executor
                if executor is not None and not f.cancelled():
                    executor.create_task(chain_up_when, f, plan, goal)

            work.add_done_callback(done)

        async def chain_up_when(f, plan, goal):
            if f.exception() is not None:
                self.get_logger().error(f"no prediction of the next step: {f.exception()!r}")
                return
            if not stale():
                chain_up(plan, goal, f.result())

        def chain_up(plan, goal, reached):
            """The chain after this answer, its plan reaching reached."""
            prediction = Prediction.of(plan, goal, reached=reached)
            tol = settings.prediction_tolerance
            hold = Prediction.of(plan, plan.goal, reached=reached) if stand_in else None
            ahead = settings.prepare_ahead
            policy.after_answer(answer_no, settings, prediction, tol, ahead, hold=hold)
            self._publish_prepared(settings)

        if publish:
            self.executor.create_task(publish_now)
        # The solve starts a little later: on a machine of few cores, the
        # caller (and any recorder) take the answer in first.
        timer = self.create_timer(PREPARE_DELAY_S, prepare_now, clock=self._steady)

    def _publish_prepared(self, settings) -> None:
        """Publish the solved step a robot whose answer for the next apex is
        late or lost runs from there, until an answer takes over, on
        prepared_step (AnswerPolicy.to_publish: each once, nothing before the
        chain is set up after the latest answer)."""
        prep = self._policy.to_publish(settings, settings.prediction_tolerance)
        if prep is None or self._follows is None:
            return
        plan, setpoint, touchdown = prep.ready
        setpoint.header.stamp = touchdown.header.stamp = Time()  # times from the apex it runs at
        stamp, frame = self._follows
        msg = convert.prepared_step_msg(
            prep.prediction,
            plan,
            setpoint,
            touchdown,
            stamp,
            frame,
            settings.units,
            interim_tolerance(settings.prediction_tolerance),
        )
        self._pub_prepared.publish(msg)
        self._published_step = (self._follows, plan)

    def _publish_answered(self, settings, plan: Plan, start, follows) -> None:
        """Publish plan, just answered for a request from start, on
        prepared_step as the step for that apex (after the answer before it,
        follows), unless it is the step last published for it: the step
        published there may have been replaced after the robot's apex, or
        another answered (a step solved during the wait), and a robot whose
        answer is lost runs the step published for its apex that reaches it
        before its touchdown (the law in docs/ros.md). Without this, such a
        robot runs another step than the planner prepares the next one after."""
        if not (settings.prepare_next and settings.plan_from_leg_state):
            return
        if not plan.robust or plan.fallback:
            return
        last = self._published_step
        if last is not None and last[0] == follows and last[1] is plan:
            return
        units, names, sp = settings.units, settings.names, plan.setpoint
        setpoint = convert.setpoint_message(plan, units, 0, names)
        touchdown = convert.touchdown_message(plan, units, 0, names)
        prediction = Prediction(tuple(start), (sp.r0_start, sp.dr0_start), tuple(plan.goal))
        tol = interim_tolerance(settings.prediction_tolerance)
        stamp, frame = follows
        msg = convert.prepared_step_msg(
            prediction, plan, setpoint, touchdown, stamp, frame, units, tol
        )
        self._pub_prepared.publish(msg)
        self._published_step = (follows, plan)

    def _on_prepared(self, prep: Prepared, settings, future) -> None:
        """(From the solver's reader thread.) Keep the prepared plan with its
        messages built, so that answering it costs only the stamps."""
        exc = future.exception()
        if exc is None:
            out = future.result()
            if out.plan is not None and not out.plan.get("fallback"):
                plan = Plan.from_dict(out.plan)
                setpoint = convert.setpoint_message(plan, settings.units, 0, settings.names)
                touchdown = convert.touchdown_message(plan, settings.units, 0, settings.names)
                prep.ready = (plan, setpoint, touchdown)
        executor = self.executor
        if executor is None:
            return

        async def settle():  # on the executor's thread, as every change of the chain
            policy = self._policy
            policy.settle(prep)  # a hold step: kept where solved
            if self._settings is None:
                return
            if isinstance(exc, WorkerDied):  # the solver process died: the warm reserve takes it
                if self._active:
                    policy.resubmit(prep, self._settings)
            elif prep.ready is not None and policy.holds(prep):
                self._publish_prepared(self._settings)
                self._extend(self._settings)

        executor.create_task(settle)
