"""Planner node `aslip_planner`: a managed (lifecycle) node that plans one step
per request and publishes the set point and touchdown schedule.

Lifecycle: configure reads and checks the parameters, starts the solver
process, loads the gait library and builds every solver (the warm-up);
activate starts serving; deactivate stops serving and keeps the built
solvers; cleanup and shutdown end the solver process. Parameter `autostart`
runs configure and activate at start-up.

Requests: the `plan` service (PlanStep) and the `plan_step` action (the same
goal and result, IPOPT progress as feedback, cancelable). A request names its
start and goal, or takes the latest `apex_state` and `goal` messages. One plan
is solved at a time; a request that arrives during a solve is answered BUSY at
once. Solves run in a child process (process.supervisor.SolverWorker), so the node keeps
answering while IPOPT works, with a second one warm in reserve should it die
(process.pair.SolverPair, `solver_reserve`).

The node spins a single-threaded executor and the handlers are coroutines that
await the solver: with rclpy's MultiThreadedExecutor the node at times took
messages and requests 0.3-3 s late.
"""

from __future__ import annotations

import concurrent.futures
import os
import threading
import time
from dataclasses import dataclass, field, replace

from aslip_planner_interfaces.action import PlanStep as PlanStepAction
from aslip_planner_interfaces.msg import ApexState, PlanStatistics, PreparedStep
from aslip_planner_interfaces.srv import PlanStep
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.msg import Transition
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.task import Future as RclpyFuture
from rclpy.wait_for_message import wait_for_message
from trajectory_msgs.msg import JointTrajectory

from ..core.clock import timing
from ..core.clock.answer_policy import (
    INTERIM_CODES,
    AnswerPolicy,
    Prepared,
    budget_left,
    interim_tolerance,
)
from ..core.clock.prediction import Prediction, next_apex, runs_off_start
from ..core.config import FALLBACKS
from ..core.methods import method_names
from ..core.plan import Plan
from ..core.requests import ErrorCode, PlanningError, check_apex, check_leg
from ..core.solve.library import check_path
from ..process.pair import SolverPair
from ..process.protocol import SOLVE
from ..process.supervisor import WorkerDied
from . import convert, health
from .health import Health
from .params import (
    ALIAS_PARAMETERS,
    LIVE_PARAMETERS,
    PLANNER_PARAMETERS,
    RENAMED_PARAMETERS,
    declare_planner_parameters,
    parameter_values,
    planner_settings,
    settings_from,
)
from .qos import DIAGNOSTICS_QOS, LATCHED, SERVICE_QOS, STATE_QOS
from .spinning import StartRefused, run_node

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
DUPLICATE_LISTEN_S = 1.5
# Where the graph holds no other node of this name, it is looked at again
# (every GRAPH_POLL_S) until this node has been up this long: the graph holds
# the other participants only once discovery has found them, which took over
# 1.9 s on a loaded machine (1.0 s was the limit, and a second planner started
# beside the first). Configure checks after the warm-up, so a warm-up of more
# than this costs no wait.
DISCOVERY_S = 4.0
GRAPH_POLL_S = 0.1
# Health levels (node.health) as diagnostic_msgs levels.
LEVELS = {
    health.OK: DiagnosticStatus.OK,
    health.WARN: DiagnosticStatus.WARN,
    health.ERROR: DiagnosticStatus.ERROR,
}


@dataclass
class Answer:
    """What a request gets back, before it becomes a response or a result."""

    code: str
    message: str
    stamp: Time = field(default_factory=Time)
    setpoint: JointTrajectory = field(default_factory=JointTrajectory)
    touchdown: JointTrajectory = field(default_factory=JointTrajectory)
    statistics: PlanStatistics = field(default_factory=PlanStatistics)

    def fill(self, out):
        """Copy into a PlanStep response or action result (the same fields)."""
        out.error_code = getattr(type(out), self.code)  # constants live on the class
        out.message = self.message
        out.apex_stamp, out.statistics = self.stamp, self.statistics
        out.setpoint, out.touchdown = self.setpoint, self.touchdown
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


class PlannerNode(LifecycleNode):
    @property
    def default_callback_group(self):
        """One reentrant group for the callbacks given none (the lifecycle
        services among them): the executor is single-threaded, so nothing runs
        at once, and a coroutine that awaits the warm-up or a solve does not
        hold the others back (a mutually exclusive group would keep get_state
        waiting for a configure)."""
        if "_one_group" not in self.__dict__:
            self._one_group = ReentrantCallbackGroup()
        return self._one_group

    def __init__(self):
        super().__init__("aslip_planner")
        self._started = time.monotonic()
        declare_planner_parameters(self)
        self._settings = None  # PlannerSettings while configured (live updates applied)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._busy = threading.Lock()
        self._worker: SolverPair | None = None
        self._active = False
        self._running_goal = None  # the action goal being solved, if any
        self._shutting_down = False
        self._state: ApexState | None = None  # latest apex_state
        self._goal: ApexState | None = None
        self._goal_seq = 0  # goal messages received so far
        # The steps prepared ahead, the stand-by and the spares, and which of
        # them answers a request (core.clock.answer_policy): this node solves
        # them in its solver process and changes them on the executor's thread.
        self._policy = AnswerPolicy(
            submit=self._submit_job,
            cancel=self._cancel_job,
            on_done=self._on_prepared,
            key_of=prepared_key,
        )
        # Where an answered plan leads (a simulation, off the executor's thread).
        self._predicting = concurrent.futures.ThreadPoolExecutor(1, "aslip-predict")
        # The latest answer's (apex_stamp, frame): the step prepared after it
        # is published on prepared_step once solved, for a robot whose answer
        # is late or lost (_publish_prepared).
        self._follows = None
        # (follows, plan) of the latest step published on prepared_step.
        self._published_step = None
        self._frame = ""  # the latest request's start frame
        self._health = Health()
        self._last = {}
        self._configuring = False  # a configure through change_state awaits its warm-up
        self._configure_started = None  # (settings, perf_counter) of the configure under way
        # Reentrant, so a request arriving while another awaits its solve is
        # taken (and answered BUSY) instead of waiting for the group.
        group = ReentrantCallbackGroup()
        self.create_subscription(ApexState, "apex_state", self._on_state, STATE_QOS)
        self.create_subscription(ApexState, "goal", self._on_goal, STATE_QOS)
        self._pub_setpoint = self.create_publisher(JointTrajectory, "setpoint_trajectory", LATCHED)
        self._pub_touchdown = self.create_publisher(JointTrajectory, "touchdown_schedule", LATCHED)
        self._pub_prepared = self.create_publisher(PreparedStep, "prepared_step", LATCHED)
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self.create_service(
            PlanStep, "plan", self._on_plan, qos_profile=SERVICE_QOS, callback_group=group
        )
        self._actions = ActionServer(
            self,
            PlanStepAction,
            "plan_step",
            execute_callback=self._execute,
            goal_callback=lambda _goal: GoalResponse.ACCEPT,
            cancel_callback=self._on_cancel,
            callback_group=group,
            goal_service_qos_profile=SERVICE_QOS,
        )
        # Safety timers and diagnostics run on the steady clock: with use_sim_time
        # a /clock that stops (or never comes) must not stop them.
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        period = 1.0 / self.get_parameter("diagnostics_rate").value
        self._diagnostics_name = f"{self.get_fully_qualified_name()}: solver"
        self.create_timer(period, self._publish_diagnostics, clock=self._steady)
        # Configure through the service without blocking the executor: the
        # stock handler stays for the other transitions.
        self._stock_change_state = self._service_change_state.callback
        self._service_change_state.callback = self._on_change_state
        self.get_logger().info("unconfigured: configure and activate it to serve plans")

    # -- lifecycle ----------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Configure at once, blocking (autostart, trigger_configure); the
        change_state service configures in the background instead
        (_on_change_state)."""
        started = self._start_configure()
        if isinstance(started, TransitionCallbackReturn):
            return started
        try:
            out = started.prepared.result(timeout=CONFIGURE_TIMEOUT_S)
        except Exception as exc:  # the worker's, or TimeoutError
            out = exc
        return self._finish_configure(out)

    async def _configure_in_background(self) -> TransitionCallbackReturn:
        started = self._start_configure()
        if isinstance(started, TransitionCallbackReturn):
            return started
        try:
            out = await self._wait_for(started.prepared, CONFIGURE_TIMEOUT_S)
        except Exception as exc:
            out = exc
        return self._finish_configure(out)

    def _start_configure(self):
        """Check the parameters and start the solver process, whose warm-up
        (the library loaded and checked against the NLP, every solver built)
        then runs on its own: the worker, or FAILURE."""
        try:
            settings = planner_settings(self)
            check_path(settings.library, settings.library_learn)
        except ValueError as exc:  # LibraryError too
            self.get_logger().error(f"configure failed: INVALID_PARAMETERS: {exc}")
            return TransitionCallbackReturn.FAILURE
        prepare = {"config": settings.config.to_dict(), "library": settings.library}
        prepare["learn"] = settings.library_learn
        prepare["leg_states"] = settings.plan_from_leg_state
        prepare["warm_recent"] = self._job(settings, None, None, None, None)["warm_recent"]
        prepare["build"] = bool(self.get_parameter("warm_up").value)
        self._configure_started = (settings, time.perf_counter())
        reserve = bool(self.get_parameter("solver_reserve").value)
        log = self.get_logger()
        self._worker = SolverPair(prepare, log.warning, reserve, on_warm=log.info)
        return self._worker

    def _finish_configure(self, out) -> TransitionCallbackReturn:
        """SUCCESS with the warm-up's answer out, or FAILURE (out an
        exception, or a failure's code) with the solver process ended."""
        settings, t0 = self._configure_started
        if self._refused_as_duplicate("configure"):
            self._release()
            return TransitionCallbackReturn.FAILURE
        try:
            if isinstance(out, Exception):
                raise out
            if out.failed:
                raise RuntimeError(f"{out.code}: {out.reason}")
            if out.warning:
                self.get_logger().warning(out.warning)
        except Exception as exc:
            self.get_logger().error(f"configure failed: warm-up: {type(exc).__name__}: {exc}")
            self._release()
            return TransitionCallbackReturn.FAILURE
        self._settings = settings
        self.get_logger().info(f"configured: solvers built in {time.perf_counter() - t0:.1f} s")
        return TransitionCallbackReturn.SUCCESS

    async def _on_change_state(self, request, response):
        """The change_state service. Configure runs as a coroutine that awaits
        the warm-up (~10 s), so the executor goes on answering get_state
        (state 'configuring' meanwhile), parameters and the plan service
        (INACTIVE); the other transitions are quick and run as rclpy runs
        them. (The duplicate-name check after the warm-up still blocks: until
        DISCOVERY_S after the node's start, and DUPLICATE_LISTEN_S more where
        the graph holds another node of this name.)"""
        sm = self._state_machine
        transition = request.transition.id
        try:
            if request.transition.label:
                transition = sm.get_transition_by_label(request.transition.label)
        except Exception:  # rclpy's RCLError: no such transition from this state
            response.success = False
            return response
        if self._configuring:
            self.get_logger().warning("change_state refused: configure is in progress")
            response.success = False
            return response
        if transition != Transition.TRANSITION_CONFIGURE:
            return self._stock_change_state(request, response)
        try:
            sm.trigger_transition_by_id(transition, True)  # to 'configuring', published
        except Exception:
            response.success = False
            return response
        initial = LifecycleState(state_id=sm.current_state[0], label=sm.current_state[1])
        self._configuring = True
        try:
            result = await self._configure_in_background()
        except Exception as exc:  # as rclpy takes a callback's exception: ERROR
            self.get_logger().error(f"configure failed: {type(exc).__name__}: {exc}")
            result = TransitionCallbackReturn.ERROR
        finally:
            self._configuring = False
        sm.trigger_transition_by_label(result.to_label(), True)
        if result == TransitionCallbackReturn.ERROR:  # to errorprocessing: on_error
            sm.trigger_transition_by_label(self.on_error(initial).to_label(), True)
        response.success = result == TransitionCallbackReturn.SUCCESS
        return response

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self._refused_as_duplicate("activate"):
            return TransitionCallbackReturn.FAILURE
        self._active = True
        self.get_logger().info("active: serving 'plan' and 'plan_step'")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = False
        self._policy.drop()
        self._policy.planned()
        self.get_logger().info("inactive: requests are answered INACTIVE; solvers kept")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def _refused_as_duplicate(self, transition: str) -> bool:
        """Whether another live node has this node's name and namespace (both
        would take every request and publish on the same topics); logs why."""
        me = (self.get_name(), self.get_namespace())
        while self.get_node_names_and_namespaces().count(me) < 2:
            if time.monotonic() >= self._started + DISCOVERY_S:
                return False
            time.sleep(GRAPH_POLL_S)
        deadline = time.monotonic() + DUPLICATE_LISTEN_S
        while (left := deadline - time.monotonic()) > 0:
            heard = {"qos_profile": DIAGNOSTICS_QOS, "time_to_wait": left}
            ok, msg = wait_for_message(DiagnosticArray, self, "/diagnostics", **heard)
            if not ok:
                break
            for status in msg.status:
                pid = {kv.key: kv.value for kv in status.values}.get("node_pid")
                if status.name == self._diagnostics_name and pid not in (None, str(os.getpid())):
                    self.get_logger().error(
                        f"{transition} refused: another node named "
                        f"{self.get_fully_qualified_name()} is running (pid {pid}); start this "
                        "one under another name or namespace (-r __node:=NAME, -r __ns:=/NS)"
                    )
                    return True
        return False

    def begin_shutdown(self):
        """Stop taking requests and stop the solve in progress (its caller is
        answered CANCELED) before the process exits."""
        self._shutting_down = True
        self._active = False
        if self._busy.locked() and self._worker is not None:
            self._worker.cancel_all()

    def idle(self) -> bool:
        return not self._busy.locked()

    def _release(self):
        self._active = False
        self._settings = None
        self._policy.forget()
        if self._worker is not None:
            self._worker.close()
            self._worker = None

    def destroy_node(self):
        self._release()
        self._predicting.shutdown(wait=False, cancel_futures=True)
        self._actions.destroy()
        return super().destroy_node()

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Every update is checked as configure checks it and refused with the
        reason; while configured, only LIVE_PARAMETERS change (and take effect
        at the next request)."""
        names = PLANNER_PARAMETERS.keys() | ALIAS_PARAMETERS.keys() | RENAMED_PARAMETERS.keys()
        changed = {p.name: p.value for p in params if p.name in names}
        if not changed:
            return SetParametersResult(successful=True)
        fixed = sorted(set(changed) - LIVE_PARAMETERS - RENAMED_PARAMETERS.keys())
        if (self._settings is not None or self._configuring) and fixed:
            return SetParametersResult(
                successful=False,
                reason=f"{', '.join(fixed)}: shapes the problem built at configure; set it "
                "while unconfigured (cleanup, set, configure)",
            )
        try:
            settings = settings_from({**parameter_values(self), **changed})
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=f"INVALID_PARAMETERS: {exc}")
        if self._settings is not None:
            self._settings = settings
        return SetParametersResult(successful=True)

    # -- inputs -------------------------------------------------------------------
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
            goal = self._goal_from(msg, settings)
        except (ValueError, convert.MessageError, PlanningError):
            return  # a request with this goal is answered INVALID_GOAL
        self._policy.goal_changed(settings, goal)

    @staticmethod
    def _goal_from(msg: ApexState, settings) -> tuple:
        units = settings.units
        apex = convert.apex_from_msg(msg, units, settings.apex_vz_tolerance)
        return check_apex("goal", apex, units=units)

    # -- steps prepared a step ahead ----------------------------------------------
    def _submit_job(self, settings, prediction: Prediction):
        """Start solving the step prediction describes in the solver process
        (the policy's submit): its future, or None where nothing is prepared."""
        if not settings.prepare_next or not settings.plan_from_leg_state:
            return None
        if self._worker is None or not self._active or self._shutting_down:
            return None
        job = self._job(settings, prediction.start, prediction.goal, prediction.leg, None)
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

    async def _answer_prepared(
        self, prep: Prepared, settings, request, stamp, budget, seq, wait_s=None, t0=None
    ):
        """The prepared plan as the answer to request (start, goal, leg) when its
        prediction holds (waiting for it within the budget, or for wait_s
        where given, when it is still being solved), or None. t0: when the
        request came (perf_counter; None: now), for the latency."""
        t0 = time.perf_counter() if t0 is None else t0
        start, goal, leg = request
        tol = settings.prediction_tolerance
        if not prep.prediction.holds(start, leg, goal, tol):
            return None
        if not prep.future.done():
            if self._worker is not None:  # the robot waits for it: before the other jobs
                self._worker.promote(prep.future)
            try:
                wait = budget if budget is not None else _unbounded_s(settings)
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
        self._prepare_soon(settings, answered, seq, (setpoint, touchdown))
        message = f"SUCCESS: prepared {plan.method} plan (solved a step ahead)"
        return Answer(ErrorCode.SUCCESS, message, stamp, setpoint, touchdown, stats)

    # -- requests -----------------------------------------------------------------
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
            settings = self._request_settings(request)
        except ValueError as exc:
            return Answer(ErrorCode.INVALID_PARAMETERS, f"INVALID_PARAMETERS: {exc}")
        start_msg = request.start[0] if request.start else self._state
        goal_msg = request.goal[0] if request.goal else self._goal
        if start_msg is None:
            return Answer("NO_STATE", "NO_STATE: no start in the request and no apex_state yet")
        if goal_msg is None:
            return Answer("NO_GOAL", "NO_GOAL: no goal in the request and no goal message yet")
        try:
            frames = settings.apex_frames
            now_ns = self.get_clock().now().nanoseconds
            convert.check_header("start", start_msg, stamped=True, frames=frames, now_ns=now_ns)
            convert.check_header("goal", goal_msg, stamped=False, frames=frames)
        except convert.HeaderError as exc:
            return Answer(exc.code, f"{exc.code}: {exc}")
        units, tol = settings.units, settings.apex_vz_tolerance
        try:
            start = check_apex("start", convert.apex_from_msg(start_msg, units, tol), units=units)
        except (convert.MessageError, PlanningError) as exc:
            return Answer(ErrorCode.INVALID_STATE, f"INVALID_STATE: {exc}")
        try:
            goal = check_apex("goal", convert.apex_from_msg(goal_msg, units, tol), units=units)
        except (convert.MessageError, PlanningError) as exc:
            return Answer(ErrorCode.INVALID_GOAL, f"INVALID_GOAL: {exc}")
        leg = None
        try:
            if settings.plan_from_leg_state:
                leg = convert.leg_from_msg(start_msg, units)
            if leg is not None:
                leg = check_leg(leg, settings.config.model)
        except (convert.MessageError, PlanningError) as exc:
            return Answer(ErrorCode.INVALID_STATE, f"INVALID_STATE: {exc}")
        budget = request.time_budget[0] if request.time_budget else None
        try:
            budget = settings.budget_s(start[0], budget, leg)
        except ValueError as exc:
            return Answer(ErrorCode.INVALID_PARAMETERS, f"INVALID_PARAMETERS: {exc}")
        stamp = start_msg.header.stamp
        self._frame = start_msg.header.frame_id
        seq = self._goal_seq
        request = (start, goal, leg)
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

    def _answer_interim(self, prep, settings, request, stamp, budget, seq, t0, why: str):
        """The interim plan (source interim) as the answer to request, made at
        t0 (perf_counter), which has no plan of its own (why); the next step
        is prepared from where it ends towards the request's goal."""
        latency = time.perf_counter() - t0
        start, goal, leg = request
        self._policy.take_interim(prep)
        plan, setpoint, touchdown = prep.ready
        setpoint.header.stamp = touchdown.header.stamp = stamp
        stats = convert.statistics_msg(plan, latency, budget, units=settings.units)
        convert.mark_source(stats, "interim", prep.prediction.errors(start, leg), settings.units)
        stats.steps_to_goal = max(2, stats.steps_to_goal + 1)  # at least one more step
        self._note(stats, latency)
        answered = (plan, start, tuple(goal))
        self._prepare_soon(settings, answered, seq, (setpoint, touchdown), stand_in=True)
        units = settings.units
        message = (
            f"SUCCESS: interim {plan.method} plan prepared a step ahead (towards apex "
            f"{units.to_si(plan.goal[0], 'length'):.3f} m, "
            f"{units.to_si(plan.goal[1], 'speed'):.3f} m/s, from the predicted apex "
            f"{stats.prediction_height_error:+.4f} m, {stats.prediction_speed_error:+.4f} m/s "
            f"off); the next step is prepared towards the goal asked for, whose own plan was "
            f"not ready: {why}"
        )
        self.get_logger().warning(message)
        return Answer(ErrorCode.SUCCESS, message, stamp, setpoint, touchdown, stats)

    def _request_settings(self, request):
        """The node's settings with the request's method and fallback, if given."""
        settings = self._settings or planner_settings(self)
        if request.method:
            if request.method not in method_names():  # registered ones too
                raise ValueError(f"method must be one of {method_names()}, got {request.method!r}")
            settings = replace(settings, config=replace(settings.config, method=request.method))
        if request.fallback:
            if request.fallback not in FALLBACKS:
                raise ValueError(f"fallback must be one of {FALLBACKS}, got {request.fallback!r}")
            settings = replace(settings, fallback=request.fallback)
        return settings

    @staticmethod
    def _job(settings, start, goal, leg, budget) -> dict:
        """A solve job for the solver process (process.child.solve's arguments)."""
        job = {"config": settings.config.to_dict(), "start": start, "goal": goal, "leg": leg}
        job.update(library=settings.library, budget_s=budget, fallback=settings.fallback)
        job.update(learn=settings.library_learn, step_bounds=settings.step_bounds)
        # Warm starts from the latest solution serve prepared steps and re-plans;
        # a learning library wants its plans solved cold.
        job["warm_recent"] = settings.prepare_next and not settings.library_learn
        return job

    async def _solve(
        self, settings, request, stamp, budget, on_progress, goal_seq, margin=ANSWER_MARGIN_S
    ) -> Answer:
        t0 = time.perf_counter()
        start, goal, leg = request
        job = self._job(settings, start, goal, leg, budget)
        # The node's own bound on the answer, on the steady clock from here:
        # the budget counts in the solver process only once it starts the job.
        # margin: what the answer may come after the budget (0 where an
        # interim answer is in hand: it is answered at the budget instead).
        if budget is None:
            bound = _unbounded_s(settings)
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
        publish = (answer.setpoint, answer.touchdown)
        self._prepare_soon(settings, (plan, start, tuple(goal)), goal_seq, publish)
        return answer

    def _hold_instead_of(self, plan, settings, request, answer) -> Prepared | None:
        """The step to answer in place of plan, solved for request, where plan
        leads to an apex with no solved step for it and a step that continues
        is held (AnswerPolicy.hold_instead); plan is then kept for a later
        apex. None: answer plan."""
        start, goal, leg = request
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
                return self._goal_from(self._goal, settings)
            except (ValueError, convert.MessageError, PlanningError):
                pass
        return tuple(goal)

    def _answer_plan(self, plan, out, settings, stamp, latency, budget) -> Answer:
        """The answer of a plan the solver process sent (out: its reply)."""
        self._policy.planned()
        stamp_ns = convert.stamp_to_ns(stamp)
        setpoint = convert.setpoint_message(plan, settings.units, stamp_ns, settings.names)
        touchdown = convert.touchdown_message(plan, settings.units, stamp_ns, settings.names)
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
        if plan.start_leg == "reset":
            message += "; leg reset: no plan started from the given leg state"
            self.get_logger().warning("no plan from the given leg state: planned from a free leg")
        if plan.fallback:
            why = f"{out.code}: {out.reason}"
            self.get_logger().warning(f"{why}; published a {plan.fallback} fallback plan")
            message = f"SUCCESS: {plan.fallback} fallback plan (not robust); {why}"
        return Answer(ErrorCode.SUCCESS, message, stamp, setpoint, touchdown, stats)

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

    # -- diagnostics --------------------------------------------------------------
    def _publish_diagnostics(self):
        busy = self._busy.locked()
        reserve = self._worker.reserve_process if self._worker else None
        values = {
            "active": self._active,
            "busy": busy,
            "plans_ok": self._health.ok,
            "plans_failed": self._health.failed,
            "client_errors": self._health.client_errors,
            "recent_failures": self._health.recent_failures,
            "node_pid": os.getpid(),
            "prepared_steps": sum(p.ready is not None for p in self._policy.chain),
            "worker_pid": self._worker.process.pid if self._worker else 0,
            "worker_restarts": self._worker.restarts if self._worker else 0,
            "reserve_pid": reserve.pid if reserve is not None else 0,
            "reserve_ready": self._worker.reserve_ready() if self._worker else False,
            **self._last,
        }
        level = LEVELS[self._health.level()]
        text = "solving" if busy else ("idle" if self._active else "inactive")
        status = convert.status(self._diagnostics_name, level, text, values)
        self._pub_diag.publish(convert.diagnostics_msg(self.get_clock().now().to_msg(), [status]))


def _unbounded_s(settings) -> float:
    """The node's bound on a call without a budget: IPOPT's wall-time limit
    per solve, for the several solves a call may run, and the warm-up of a
    replaced solver process."""
    return 6.0 * settings.config.max_wall_time + 30.0


def _autostart(node: PlannerNode) -> None:
    if node.get_parameter("autostart").value:
        if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            raise StartRefused("autostart: configure failed (the reason above); exiting")
        if node.trigger_activate() != TransitionCallbackReturn.SUCCESS:
            raise StartRefused("autostart: activate failed (the reason above); exiting")


def main(args=None):
    return run_node(PlannerNode, args, setup=_autostart)


if __name__ == "__main__":
    main()
