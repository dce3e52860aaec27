"""The planner node over real DDS, in its own process: error codes, the
documented interface (msg_schemas/), and that it keeps serving."""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import NodeNameNonExistentError  # noqa: E402
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from aslip_planner_ros.core.config import PlannerConfig  # noqa: E402
from aslip_planner_ros.core.model import Units  # noqa: E402
from aslip_planner_ros.core.solver import plan_step  # noqa: E402
from aslip_planner_ros.ros import convert  # noqa: E402
from aslip_planner_ros.ros.planner_node import LATCHED, STATE_QOS  # noqa: E402
from aslip_planner_ros.ros.spinning import BackgroundSpinner  # noqa: E402

from .ros_harness import domain_for_tests, init_client, start_node, stop, wait_until  # noqa: E402

SCHEMAS = Path(__file__).resolve().parents[1] / "msg_schemas"
UNITS = Units()  # the node's defaults: l0 = 1 m, m = 1 kg, g = 9.81
V = math.sqrt(9.81)


class Client:
    """A test-side node: publishes apex_state and goal, calls plan, listens."""

    def __init__(self):
        self.node = rclpy.create_node("aslip_test_client")
        self.pub_state = self.node.create_publisher(Odometry, "apex_state", STATE_QOS)
        self.pub_goal = self.node.create_publisher(Odometry, "goal", STATE_QOS)
        self.plan = self.node.create_client(Trigger, "plan")
        self.params = self.node.create_client(SetParameters, "/aslip_planner/set_parameters")
        self.setpoints, self.touchdowns, self.diagnostics = [], [], []
        self.node.create_subscription(
            JointTrajectory, "setpoint_trajectory", self.setpoints.append, LATCHED
        )
        self.node.create_subscription(
            JointTrajectory, "touchdown_schedule", self.touchdowns.append, LATCHED
        )
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 10)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.spinner = BackgroundSpinner(self.executor).start()

    def send(self, pub, height, speed, stamp_ns=5_000_000_000, vz=0.0):
        msg = convert.odometry_from_apex(1.0, 1.0, UNITS, stamp_ns)
        msg.pose.pose.position.z = float(height)
        msg.twist.twist.linear.x = float(speed)
        msg.twist.twist.linear.z = float(vz)
        pub.publish(msg)
        time.sleep(0.3)

    def call(self, client=None, request=None, timeout=60.0):
        client = client or self.plan
        future = client.call_async(request or Trigger.Request())
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        assert done.wait(timeout), "no answer"
        return future.result()

    def set_param(self, name, value):
        if isinstance(value, str):
            v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
        else:
            v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))
        p = Parameter(name=name, value=v)
        res = self.call(self.params, SetParameters.Request(parameters=[p]))
        assert res.results[0].successful, res.results[0].reason


@pytest.fixture(scope="module")
def planner(tmp_path_factory):
    domain = domain_for_tests(1)
    init_client(domain)
    log = tmp_path_factory.mktemp("planner") / "planner.log"
    # No time budget: these tests time cold robust solves (the deadline has its own).
    proc = start_node("planner_node", {"time_budget": -1.0}, log)
    client = Client()
    assert client.plan.wait_for_service(timeout_sec=30), log.read_text()
    # apex_state and goal are volatile: publish only once the planner reads them.
    for pub in (client.pub_state, client.pub_goal):
        assert wait_until(lambda p=pub: p.get_subscription_count() >= 1, timeout=30)
    yield client, proc
    assert client.spinner.stop()
    client.node.destroy_node()
    rclpy.try_shutdown()
    stop(proc)


def _code(response):
    return response.message.split(":", 1)[0]


def test_every_error_code_and_the_node_keeps_serving(planner):
    client, proc = planner
    # Nothing received yet.
    assert _code(client.call()) == "NO_STATE"
    client.send(client.pub_state, 1.1, V)
    assert _code(client.call()) == "NO_GOAL"
    client.send(client.pub_goal, 1.1, V)
    # Bad apex states and goals: NaN, not an apex, too low, negative speed.
    for height, speed, vz in ((math.nan, V, 0.0), (1.1, V, 0.5), (0.4, V, 0.0)):
        client.send(client.pub_state, height, speed, vz=vz)
        res = client.call()
        assert not res.success and _code(res) == "INVALID_STATE", res.message
    client.send(client.pub_state, 1.1, V)
    client.send(client.pub_goal, 1.1, -1.0)
    assert _code(client.call()) == "INVALID_GOAL"
    # Unreachable goal: 2.5 sqrt(g l0) from 1.0 in one step.
    client.send(client.pub_goal, 1.1, 2.5 * V)
    res = client.call()
    assert _code(res) == "INFEASIBLE", res.message
    # A solve-time limit too short for any solve.
    client.send(client.pub_goal, 1.1, V)
    client.set_param("solve_time_limit", 0.002)
    res = client.call()
    assert _code(res) == "TIMEOUT", res.message
    client.set_param("solve_time_limit", 10.0)
    # Two calls at once: whichever the node takes second is answered BUSY while
    # the other solves (the order in which they arrive is up to DDS).
    answers = []
    first = threading.Thread(target=lambda: answers.append(client.call()))
    first.start()
    time.sleep(0.05)
    answers.append(client.call())
    first.join()
    codes = sorted("OK" if a.success else _code(a) for a in answers)
    assert codes == ["BUSY", "OK"], [a.message for a in answers]
    # Still alive and serving a valid request.
    assert proc.poll() is None
    n_before = len(client.setpoints)
    res = client.call()
    assert res.success and res.message.startswith("method=robust"), res.message
    assert wait_until(lambda: len(client.setpoints) > n_before)


def test_published_plan_is_the_core_plan(planner):
    client, _ = planner
    stamp = 7_000_000_000
    client.send(client.pub_state, 1.12, 0.95 * V, stamp_ns=stamp)
    client.send(client.pub_goal, 1.1, V)
    assert client.call().success

    def stamped(msgs):
        return [m for m in msgs if convert.stamp_to_ns(m.header.stamp) == stamp]

    assert wait_until(lambda: stamped(client.setpoints) and stamped(client.touchdowns))
    msg = stamped(client.setpoints)[-1]
    core = plan_step(PlannerConfig(), (1.12, 0.95), (1.1, 1.0))
    expect = convert.setpoint_message(core, UNITS, stamp)
    assert len(msg.points) == len(expect.points)
    for got, want in zip(msg.points, expect.points):
        assert got.time_from_start == want.time_from_start
        assert got.positions[0] == pytest.approx(want.positions[0], abs=1e-9)
        assert got.accelerations[0] == pytest.approx(want.accelerations[0], abs=1e-7)
    td = stamped(client.touchdowns)[-1]
    assert list(td.joint_names) == ["leg_touchdown_angle"]


def _last_diagnostics(client):
    n = len(client.diagnostics)
    assert wait_until(lambda: len(client.diagnostics) > n, timeout=5)
    status = client.diagnostics[-1].status[0]
    return status, {kv.key: kv.value for kv in status.values}


def test_time_budget_gives_timeout_or_a_flagged_fallback(planner):
    """A cold robust solve that takes seconds, asked with a 0.2 s budget:
    TIMEOUT when no fallback is allowed; with fallback min_effort, a published
    minimum-effort plan that the answer and the diagnostics flag as not robust."""
    client, proc = planner
    stamp = 9_000_000_000
    client.send(client.pub_state, 1.11, 0.605 * V, stamp_ns=stamp)
    client.send(client.pub_goal, 1.163, 1.154 * V)
    client.set_param("time_budget", 0.2)
    try:
        t0 = time.perf_counter()
        res = client.call()
        took = time.perf_counter() - t0
        assert not res.success and _code(res) == "TIMEOUT", res.message
        assert took < 0.2 + 1.0, took
        client.set_param("fallback", "min_effort")
        n_before = len(client.setpoints)
        t0 = time.perf_counter()
        res = client.call()
        took = time.perf_counter() - t0
        assert res.success and res.message.startswith("TIMEOUT:"), res.message
        assert "fallback=min_effort (not robust)" in res.message
        assert "method=min_effort" in res.message and f"apex_stamp_ns={stamp}" in res.message
        assert took < 0.2 + 1.0, took
        assert wait_until(lambda: len(client.setpoints) > n_before)
        status, values = _last_diagnostics(client)
        assert values["fallback"] == "min_effort" and values["robust"] == "False"
        assert status.level == DiagnosticStatus.WARN
    finally:
        client.set_param("time_budget", -1.0)
        client.set_param("fallback", "none")
    assert proc.poll() is None


def test_diagnostics_flow_with_solver_statistics(planner):
    client, _ = planner
    client.send(client.pub_state, 1.1, V)
    client.send(client.pub_goal, 1.1, V)
    assert client.call().success  # so that there are statistics of a last plan
    n = len(client.diagnostics)
    time.sleep(1.2)
    assert len(client.diagnostics) >= n + 2  # 2 Hz
    status = client.diagnostics[-1].status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert status.name == "aslip_planner: solver"
    assert {"busy", "plans_ok", "plans_failed", "status", "latency"} <= values.keys()


QOS_WORDS = {
    "reliability": {
        ReliabilityPolicy.RELIABLE: "reliable",
        ReliabilityPolicy.BEST_EFFORT: "best_effort",
    },
    "durability": {
        DurabilityPolicy.TRANSIENT_LOCAL: "transient_local",
        DurabilityPolicy.VOLATILE: "volatile",
    },
}


def _endpoints(node, schema):
    full = schema["name"] if schema["name"].startswith("/") else "/" + schema["name"]
    if schema["kind"] == "service":
        return [
            name
            for name, _ in node.get_service_names_and_types_by_node("aslip_planner", "/")
            if name == full
        ]
    if schema["direction"] == "publishes":
        infos = node.get_publishers_info_by_topic(full)
    else:
        infos = node.get_subscriptions_info_by_topic(full)
    return [i for i in infos if i.node_name == "aslip_planner"]


def _graph_has(node, schemas) -> bool:
    try:
        return all(_endpoints(node, s) for s in schemas)
    except NodeNameNonExistentError:
        return False


def test_running_node_matches_msg_schemas(planner):
    client, _ = planner
    node = client.node
    schemas = [yaml.safe_load(p.read_text()) for p in sorted(SCHEMAS.glob("*.yaml"))]
    mine = [s for s in schemas if s["node"] == "aslip_planner"]
    assert {s["name"] for s in mine} >= {
        "apex_state",
        "goal",
        "plan",
        "setpoint_trajectory",
        "touchdown_schedule",
        "/diagnostics",
    }
    # The graph is discovered, not announced: wait until every endpoint is known.
    assert wait_until(lambda: _graph_has(node, mine), timeout=30), "endpoints not discovered"
    services = dict(node.get_service_names_and_types_by_node("aslip_planner", "/"))
    for s in mine:
        full = s["name"] if s["name"].startswith("/") else "/" + s["name"]
        if s["kind"] == "service":
            assert services[full] == [s["type"]]
            continue
        info = _endpoints(node, s)[0]
        assert info.topic_type == s["type"], full
        qos = info.qos_profile
        assert QOS_WORDS["reliability"][qos.reliability] == s["qos"]["reliability"], full
        assert QOS_WORDS["durability"][qos.durability] == s["qos"]["durability"], full
