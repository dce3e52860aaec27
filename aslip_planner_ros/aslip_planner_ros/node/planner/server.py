"""Planner node `aslip_planner`: a managed (lifecycle) node that plans one step
per request and publishes the set point and touchdown schedule, a policy
plan's stance feedback beside them (setpoint_policy; empty for open-loop
plans), and views of them (node/planner/views.py).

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
import threading
import time

from aslip_planner_interfaces.action import PlanStep as PlanStepAction
from aslip_planner_interfaces.msg import ApexState, PreparedStep, SetpointPolicy
from aslip_planner_interfaces.srv import PlanStep
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.action import ActionServer, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from trajectory_msgs.msg import JointTrajectory

from ...core.clock.answer_policy import AnswerPolicy
from ...process.pair import SolverPair
from ..health import Health
from ..params import declare_planner_parameters
from ..qos import DIAGNOSTICS_QOS, LATCHED, SERVICE_QOS, STATE_QOS
from ..spinning import StartRefused, run_node
from .answering import Answering
from .answers import prepared_key
from .diagnostics import Diagnostics
from .duplicate import DuplicateGuard
from .lifecycle import Lifecycle
from .preparation import Preparation
from .serving import Serving
from .views import Views


class PlannerNode(
    Lifecycle, DuplicateGuard, Preparation, Serving, Answering, Diagnostics, Views, LifecycleNode
):
    """The planner node: its topics, services and action, and the state the
    parts (lifecycle, preparation, serving, answering, diagnostics) share."""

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
        self._pub_policy = self.create_publisher(SetpointPolicy, "setpoint_policy", LATCHED)
        self._create_view_publishers()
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
