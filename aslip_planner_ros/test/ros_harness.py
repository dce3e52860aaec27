"""Start nodes as real processes on a loopback-only domain of the test run's own."""

from __future__ import annotations

import atexit
import importlib.util
import os
import subprocess
import threading
import time
from contextlib import contextmanager
from pathlib import Path

from aslip_planner_ros.tools.closed_loop import node_command
from aslip_planner_ros.tools.localhost_dds import apply_loopback_env

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load_example(name: str):
    """A module of the package's examples/, imported from its file."""
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@contextmanager
def spinning(node):
    """Spin node on an executor in a thread of its own until the block ends;
    the node is destroyed after."""
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.02)

    spinner = threading.Thread(target=spin)
    spinner.start()
    try:
        yield node
    finally:
        stop.set()
        spinner.join(5)
        node.destroy_node()


def domain_for_tests(salt: int = 0) -> int:
    return 1 + (os.getpid() * 7 + salt) % 100


# Every node this test process started: a test that fails before it stops its
# node would otherwise leave it running, and a later run whose domain matches
# finds it there (a second planner of the same name refuses to configure).
_STARTED: list = []


def start_node(name: str, params: dict, log_path) -> subprocess.Popen:
    log = open(log_path, "w")
    proc = subprocess.Popen(
        node_command(name, params), env=dict(os.environ), stdout=log, stderr=subprocess.STDOUT
    )
    _STARTED.append(proc)
    return proc


@atexit.register
def _stop_the_nodes_left_running() -> None:
    for proc in _STARTED:
        stop(proc)


def stop(proc: subprocess.Popen) -> int:
    if proc.poll() is None:
        proc.send_signal(2)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def init_client(domain: int):
    apply_loopback_env(domain)
    import rclpy

    rclpy.init()
    return rclpy


def wait_until(pred, timeout=20.0, step=0.05):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(step)
    return False


class PlannerClient:
    """A test-side node that talks to the planner the way a robot's controller
    would: only rclpy and the generated types (no import of this package's
    ROS layer). Spins in a thread of its own."""

    def __init__(self, name="aslip_test_client"):
        import rclpy
        from aslip_planner_interfaces.action import PlanStep as PlanStepAction
        from aslip_planner_interfaces.msg import ApexState, PreparedStep
        from aslip_planner_interfaces.srv import PlanStep
        from diagnostic_msgs.msg import DiagnosticArray
        from lifecycle_msgs.srv import ChangeState, GetState
        from rclpy.action import ActionClient
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from trajectory_msgs.msg import JointTrajectory

        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        state_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.node = rclpy.create_node(name)
        self.pub_state = self.node.create_publisher(ApexState, "apex_state", state_qos)
        self.pub_goal = self.node.create_publisher(ApexState, "goal", state_qos)
        self.plan = self.node.create_client(PlanStep, "plan")
        self.action = ActionClient(self.node, PlanStepAction, "plan_step")
        self.change_state = self.node.create_client(ChangeState, "/aslip_planner/change_state")
        self.get_state = self.node.create_client(GetState, "/aslip_planner/get_state")
        from rcl_interfaces.srv import SetParameters

        self.set_params = self.node.create_client(SetParameters, "/aslip_planner/set_parameters")
        self.setpoints, self.touchdowns, self.diagnostics = [], [], []
        self.node.create_subscription(
            JointTrajectory, "setpoint_trajectory", self.setpoints.append, latched
        )
        self.node.create_subscription(
            JointTrajectory, "touchdown_schedule", self.touchdowns.append, latched
        )
        self.prepared = []  # prepared_step messages
        self.node.create_subscription(PreparedStep, "prepared_step", self.prepared.append, latched)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 10)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._stop = False
        import threading

        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stop:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        self._stop = True
        self._thread.join(5)
        self.action.destroy()
        self.node.destroy_node()

    # -- calls --------------------------------------------------------------------
    @staticmethod
    def wait_done(future, timeout=60.0) -> bool:
        import threading

        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        return done.wait(timeout)

    @classmethod
    def wait(cls, future, timeout=60.0):
        assert cls.wait_done(future, timeout), "no answer"
        return future.result()

    def transition(self, label: str) -> bool:
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState

        ids = {
            "configure": Transition.TRANSITION_CONFIGURE,
            "activate": Transition.TRANSITION_ACTIVATE,
            "deactivate": Transition.TRANSITION_DEACTIVATE,
            "cleanup": Transition.TRANSITION_CLEANUP,
        }
        request = ChangeState.Request(transition=Transition(id=ids[label]))
        return self.wait(self.change_state.call_async(request), timeout=300).success

    def set_bool(self, name: str, value: bool) -> bool:
        """Set a boolean parameter of the planner through its parameter service."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        value = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
        request = SetParameters.Request(parameters=[Parameter(name=name, value=value)])
        return self.wait(self.set_params.call_async(request)).results[0].successful

    def set_param(self, name: str, value) -> tuple:
        """Set one planner parameter through its parameter service, as any
        participant on the domain can: (successful, reason)."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        if value == []:  # an empty list says no type of its own
            param = Parameter(name, Parameter.Type.DOUBLE_ARRAY, [])
        else:
            param = Parameter(name, value=value)
        msg = param.to_parameter_msg()
        result = self.wait(self.set_params.call_async(SetParameters.Request(parameters=[msg])))
        return result.results[0].successful, result.results[0].reason

    def get_param(self, name: str):
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        if not hasattr(self, "_get_params"):
            self._get_params = self.node.create_client(
                GetParameters, "/aslip_planner/get_parameters"
            )
        result = self.wait(self._get_params.call_async(GetParameters.Request(names=[name])))
        return parameter_value_to_python(result.values[0])

    def state(self, tries: int = 4) -> str:
        """The planner's lifecycle state. A query, so it is asked again when no
        answer comes within 15 s: a reply sent before DDS matched this new
        caller's reply reader is lost (seen once in a fresh-clone run: the
        first get_state of a test got no answer in 60 s)."""
        from lifecycle_msgs.srv import GetState

        for _ in range(tries - 1):
            future = self.get_state.call_async(GetState.Request())
            if self.wait_done(future, 15.0):
                return future.result().current_state.label
            self.get_state.remove_pending_request(future)
        return self.wait(self.get_state.call_async(GetState.Request())).current_state.label

    @staticmethod
    def apex(height, speed, stamp_ns=5_000_000_000, vz=0.0, frame="map"):
        """An ApexState in SI from height [m] and speed [m/s]."""
        from aslip_planner_interfaces.msg import ApexState
        from builtin_interfaces.msg import Time

        msg = ApexState(height=float(height), speed=float(speed), vertical_speed=float(vz))
        msg.header.stamp = Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
        msg.header.frame_id = frame
        msg.leg_setpoint = msg.leg_setpoint_rate = float("nan")
        return msg

    def request(self, start=None, goal=None, **fields):
        from aslip_planner_interfaces.srv import PlanStep

        req = PlanStep.Request(**fields)
        req.start = [start] if start is not None else []
        req.goal = [goal] if goal is not None else []
        return req

    def call(self, start=None, goal=None, timeout=120.0, **fields):
        return self.wait(self.plan.call_async(self.request(start, goal, **fields)), timeout)

    def call_async(self, start=None, goal=None, **fields):
        return self.plan.call_async(self.request(start, goal, **fields))

    def solving(self, start, goal, timeout=60.0, **fields):
        """Send a plan_step action goal and return once its solve is known to
        run (its first progress feedback, IPOPT's first iteration in the
        solver process): (goal handle, result future). A fault injected then
        strikes mid-solve on a machine of any speed."""
        from aslip_planner_interfaces.action import PlanStep as PlanStepAction

        assert self.action.wait_for_server(timeout_sec=10)
        goal_msg = PlanStepAction.Goal(start=[start], goal=[goal], **fields)
        feedback = []
        handle = self.wait(self.action.send_goal_async(goal_msg, feedback.append), timeout)
        assert handle.accepted
        result = handle.get_result_async()
        assert wait_until(lambda: feedback or result.done(), timeout), "no feedback"
        assert not result.done(), f"answered before any progress: {result.result().result}"
        return handle, result


def code_name(response) -> str:
    """The name of a PlanStep response's (or action result's) error code."""
    from aslip_planner_interfaces.srv import PlanStep

    return error_codes(PlanStep.Response)[response.error_code]


def error_codes(cls) -> dict:
    """{value: name} of a generated type's constants (they live on its metaclass)."""
    names = [n for n in dir(type(cls)) if n.isupper() and not n.startswith("_")]
    return {getattr(cls, n): n for n in names}
