"""The planner node over real DDS, in its own process, driven the way a
robot's controller would: lifecycle transitions through its services, typed
PlanStep requests and the plan_step action (ros_harness.PlannerClient uses only
rclpy and the generated types). Error codes, the documented interface
(msg_schemas/), and that it keeps serving."""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.ros  # needs ROS 2: pytest -m "not ros" runs the core alone

rclpy = pytest.importorskip("rclpy")

from aslip_planner_interfaces.action import PlanStep as PlanStepAction  # noqa: E402
from aslip_planner_interfaces.srv import PlanStep  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from rclpy.node import NodeNameNonExistentError  # noqa: E402
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy  # noqa: E402

from aslip_planner_ros.core.config import PlannerConfig  # noqa: E402
from aslip_planner_ros.core.model import Units  # noqa: E402
from aslip_planner_ros.core.requests import ErrorCode  # noqa: E402
from aslip_planner_ros.core.solve.solver import plan_step  # noqa: E402
from aslip_planner_ros.node import convert  # noqa: E402
from aslip_planner_ros.node.params import TRAJECTORY_PARAMETERS  # noqa: E402

from .ros_harness import (  # noqa: E402
    PlannerClient,
    code_name,
    domain_for_tests,
    error_codes,
    init_client,
    load_example,
    spinning,
    start_node,
    stop,
    wait_until,
)

SCHEMAS = Path(__file__).resolve().parents[1] / "msg_schemas"
UNITS = Units()  # the node's defaults: l0 = 1 m, m = 1 kg, g = 9.81
V = math.sqrt(9.81)
STEADY = (PlannerClient.apex(1.1, V), PlannerClient.apex(1.1, V))
# One-step changes no robust plan reaches (as test_faults' LONG): every cold
# attempt runs before the answer, seconds on a machine of any speed, so a
# call or a cancel sent on the first progress feedback arrives mid-solve.
LONG = (PlannerClient.apex(1.0, 1.5 * V), PlannerClient.apex(1.15, 2.1 * V))
LONG2 = (PlannerClient.apex(1.05, 1.5 * V), PlannerClient.apex(1.2, 2.1 * V))
# A wide one-step change that a robust plan reaches.
WIDE = (PlannerClient.apex(1.0, 0.9 * V), PlannerClient.apex(1.15, 1.5 * V))


@pytest.fixture(scope="module")
def planner(tmp_path_factory):
    domain = domain_for_tests(1)
    init_client(domain)
    log = tmp_path_factory.mktemp("planner") / "planner.log"
    # No time budget: these tests time cold robust solves (the budget has its
    # own), and compare answers with the core's plans for the same request: no
    # steps prepared ahead, no warm starts from the last solution
    # (test_steps_prepared_ahead has its own node).
    proc = start_node("planner_node", {"time_budget": -1.0, "prepare_next": False}, log)
    client = PlannerClient()
    assert client.plan.wait_for_service(timeout_sec=30), log.read_text()
    assert client.change_state.wait_for_service(timeout_sec=30)
    yield client, proc, log
    client.close()
    rclpy.try_shutdown()
    assert stop(proc) == 0, log.read_text()[-3000:]
    # A clean exit: no traceback, no "Bad file descriptor" from a process pool.
    assert "Traceback" not in log.read_text() and "Bad file descriptor" not in log.read_text()


@pytest.fixture
def active(planner):
    """The planner, brought to active if a test before left it otherwise."""
    client = planner[0]
    state = client.state()
    if state == "unconfigured":
        assert client.transition("configure")
        state = client.state()
    if state == "inactive":
        assert client.transition("activate")
    assert client.state() == "active"
    return planner


def _diagnostics(client):
    n = len(client.diagnostics)
    assert wait_until(lambda: len(client.diagnostics) > n, timeout=5)
    status = client.diagnostics[-1].status[0]
    return status, {kv.key: kv.value for kv in status.values}


def test_error_code_constants_are_the_core_codes():
    for cls in (PlanStep.Response, PlanStepAction.Result):
        names = error_codes(cls)
        assert sorted(names.values()) == sorted(ErrorCode.ALL)
        assert len(names) == len(ErrorCode.ALL)  # distinct values
    assert error_codes(PlanStep.Response) == error_codes(PlanStepAction.Result)


def test_lifecycle_from_another_process(planner):
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    client, proc, log = planner
    assert client.state() == "unconfigured"
    assert code_name(client.call(*STEADY)) == "INACTIVE"
    # Configure builds every solver (seconds) in the background: meanwhile the
    # node answers get_state, plan calls and parameter updates, and refuses
    # another transition.
    request = ChangeState.Request(transition=Transition(id=Transition.TRANSITION_CONFIGURE))
    configure = client.change_state.call_async(request)
    assert wait_until(lambda: client.state() == "configuring", timeout=10)
    assert code_name(client.call(*STEADY)) == "INACTIVE"
    assert client.set_param("control_points", 12) == (
        False,
        "control_points: shapes the problem built at configure; set it while unconfigured "
        "(cleanup, set, configure)",
    )
    assert not client.transition("activate")
    assert not configure.done()  # each answer above came while configure was running
    assert client.wait(configure, timeout=300).success, log.read_text()
    assert client.state() == "inactive"
    assert code_name(client.call(*STEADY)) == "INACTIVE"
    assert client.transition("activate")
    assert client.state() == "active"
    res = client.call(*STEADY)
    assert code_name(res) == "SUCCESS", res.message
    _, values = _diagnostics(client)
    worker = values["worker_pid"]
    # Deactivate keeps the solver process (and its built solvers) ...
    assert client.transition("deactivate")
    assert code_name(client.call(*STEADY)) == "INACTIVE"
    assert client.transition("activate")
    assert code_name(client.call(*STEADY)) == "SUCCESS"
    assert _diagnostics(client)[1]["worker_pid"] == worker
    # ... cleanup ends it; configure starts and warms up a new one.
    assert client.transition("deactivate") and client.transition("cleanup")
    assert client.state() == "unconfigured"
    assert client.transition("configure") and client.transition("activate")
    assert code_name(client.call(*STEADY)) == "SUCCESS"
    assert _diagnostics(client)[1]["worker_pid"] != worker
    assert proc.poll() is None


def test_every_error_code_and_the_node_keeps_serving(active):
    client, proc, _ = active
    apex = client.apex
    # Nothing in the request and nothing received on the topics yet.
    assert code_name(client.call()) == "NO_STATE"
    client.pub_state.publish(apex(1.1, V, stamp_ns=3_000_000_000))
    assert wait_until(lambda: code_name(client.call()) == "NO_GOAL", timeout=10)
    client.pub_goal.publish(apex(1.1, V))
    # Empty fields fall back to the latest topics.
    assert wait_until(lambda: code_name(client.call()) == "SUCCESS", timeout=10)
    assert convert.stamp_to_ns(client.call().apex_stamp) == 3_000_000_000
    good = apex(1.1, V)
    # Bad starts: NaN, not an apex, too low, SI values far outside the range.
    for bad in (apex(math.nan, V), apex(1.1, V, vz=0.5), apex(0.4, V), apex(1.1, 1e9)):
        res = client.call(bad, good)
        assert code_name(res) == "INVALID_STATE", res.message
        assert res.message.startswith("INVALID_STATE:") and not res.setpoint.points
    res = client.call(good, apex(1.1, -1.0))
    assert code_name(res) == "INVALID_GOAL", res.message
    for fields in ({"method": "fastest"}, {"fallback": "maybe"}, {"time_budget": [math.nan]}):
        res = client.call(good, good, **fields)
        assert code_name(res) == "INVALID_PARAMETERS", (fields, res.message)
    # A goal beyond one step (2.5 sqrt(g l0) from 1.0): the first of 3 steps.
    far = apex(1.1, 2.5 * V)
    res = client.call(good, far, method="min_effort")
    assert code_name(res) == "SUCCESS" and res.statistics.steps_to_goal == 3, res.message
    assert res.statistics.step_goal_speed == pytest.approx(1.5 * V) and "step 1 of 3" in res.message
    assert res.statistics.peak_leg_force > 9.81 and 0 < res.statistics.min_leg_length < 1.0
    # Asked of one step (multi_step off), it is unreachable: INFEASIBLE.
    assert client.set_bool("multi_step", False)
    res = client.call(good, far, method="min_effort")
    assert client.set_bool("multi_step", True)
    assert code_name(res) == "INFEASIBLE", res.message
    assert res.statistics.solver_status and res.statistics.latency > 0
    # A call while another solves is answered BUSY (no queue), and the solve
    # it came during goes on (here: canceled by its caller).
    handle, first = client.solving(*LONG)
    assert code_name(client.call(*STEADY)) == "BUSY"
    client.wait(handle.cancel_goal_async())
    assert code_name(client.wait(first).result) == "CANCELED"
    # Still alive and serving a valid request.
    assert proc.poll() is None
    res = client.call(*STEADY)
    assert code_name(res) == "SUCCESS" and res.statistics.method == "robust"
    assert res.statistics.robust and not res.statistics.fallback


def test_every_listed_parameter_answers_a_get(active):
    """A GetParameters request naming every listed parameter (what `ros2
    param dump` sends) returns a value for each: one without a value made the
    request answer none at all. The earlier names hold their "not set" value."""
    from rcl_interfaces.srv import GetParameters, ListParameters
    from rclpy.parameter import parameter_value_to_python

    client = active[0]
    node = client.node
    listing = node.create_client(ListParameters, "/aslip_planner/list_parameters")
    getting = node.create_client(GetParameters, "/aslip_planner/get_parameters")
    try:
        assert listing.wait_for_service(timeout_sec=10) and getting.wait_for_service(10)
        names = client.wait(listing.call_async(ListParameters.Request())).result.names
        assert {"method", "ground_offsets", "disturbances", "min_leg_length"} <= set(names)
        values = client.wait(getting.call_async(GetParameters.Request(names=names))).values
        assert len(values) == len(names) > 40
        got = dict(zip(names, (parameter_value_to_python(v) for v in values)))
        assert got["method"] == "robust" and got["ground_offsets"] == [0.1, 0.05, -0.05, -0.1]
        assert math.isnan(got["min_leg_length"]) and math.isnan(got["disturbances"][0])
    finally:
        node.destroy_client(listing)
        node.destroy_client(getting)


def test_inputs_with_a_wrong_meaning_get_their_codes(active):
    """A budget the node cannot keep, half a leg state, a start stamped years
    ahead of the node's clock: each its code, nothing published, and the node
    serves on."""
    client, proc, _ = active
    n_before = len(client.setpoints)
    res = client.call(*STEADY, time_budget=[1e308])
    assert code_name(res) == "INVALID_PARAMETERS" and "time_budget" in res.message, res.message
    half = client.apex(1.1, V)
    half.leg_setpoint = 0.9
    res = client.call(half, STEADY[1])
    assert code_name(res) == "INVALID_STATE" and "half a leg state" in res.message, res.message
    now_ns = time.time_ns()  # the node runs on the system clock here
    late = client.apex(1.1, V, stamp_ns=now_ns + 7 * 365 * 86400 * 10**9)
    res = client.call(late, STEADY[1])
    assert code_name(res) == "INVALID_STAMP" and "ahead of the node's clock" in res.message
    soon = client.apex(1.1, V, stamp_ns=now_ns + int(0.5e9))  # an apex a moment ahead
    res = client.call(soon, STEADY[1])
    assert code_name(res) == "SUCCESS", res.message
    assert wait_until(lambda: len(client.setpoints) == n_before + 1)
    assert proc.poll() is None


def test_time_budget_gives_timeout_or_a_flagged_fallback(active):
    """A cold robust solve that runs for seconds, asked with a 0.2 s budget:
    TIMEOUT when no fallback is allowed; with fallback min_effort, a
    minimum-effort plan that the answer and the diagnostics flag as not robust."""
    client, proc, _ = active
    t0 = time.perf_counter()
    res = client.call(*LONG, time_budget=[0.2])
    took = time.perf_counter() - t0
    assert code_name(res) == "TIMEOUT", res.message
    assert took < 0.2 + 1.0, took
    assert res.statistics.time_budget == pytest.approx(0.2)
    n_before = len(client.setpoints)
    res = client.call(*LONG, time_budget=[0.2], fallback="min_effort")
    assert code_name(res) == "SUCCESS", res.message
    s = res.statistics
    assert s.fallback == "min_effort" and s.method == "min_effort" and not s.robust
    assert "not robust" in res.message and "TIMEOUT" in res.message
    assert res.setpoint.points and res.touchdown.points
    assert wait_until(lambda: len(client.setpoints) > n_before)
    status, values = _diagnostics(client)
    assert values["fallback"] == "min_effort" and values["robust"] == "False"
    assert status.level == DiagnosticStatus.WARN
    assert proc.poll() is None


def test_response_and_topics_carry_the_core_plan(active):
    client, _, _ = active
    stamp = 7_000_000_000
    n_before = len(client.setpoints)
    res = client.call(client.apex(1.12, 0.95 * V, stamp_ns=stamp), client.apex(1.1, V))
    assert code_name(res) == "SUCCESS", res.message
    assert convert.stamp_to_ns(res.apex_stamp) == stamp
    assert convert.stamp_to_ns(res.setpoint.header.stamp) == stamp
    core = plan_step(PlannerConfig(), (1.12, 0.95), (1.1, 1.0))
    expect = convert.setpoint_message(core, UNITS, stamp)
    assert len(res.setpoint.points) == len(expect.points)
    for got, want in zip(res.setpoint.points, expect.points):
        assert got.time_from_start == want.time_from_start
        assert got.positions[0] == pytest.approx(want.positions[0], abs=1e-9)
        assert got.accelerations[0] == pytest.approx(want.accelerations[0], abs=1e-7)
    assert list(res.touchdown.joint_names) == ["leg_touchdown_angle"]
    s = res.statistics
    assert s.iterations == core.solver.iterations and s.hessian == core.solver.hessian
    assert s.solve_time > 0 and s.latency >= s.solve_time and s.constraint_violation < 1e-6
    # The latched topic holds the same trajectory.
    assert wait_until(lambda: len(client.setpoints) > n_before)
    assert client.setpoints[-1].points == res.setpoint.points
    # Joint names and the touchdown angle's sign are live parameters.
    changes = {"setpoint_joint": "knee_length", "touchdown_joint": "hip_pitch"}
    changes["touchdown_angle_convention"] = "rep103"
    try:
        for name, value in changes.items():
            assert client.set_param(name, value) == (True, "")
        rep = client.call(client.apex(1.12, 0.95 * V, stamp_ns=stamp), client.apex(1.1, V))
        assert list(rep.setpoint.joint_names) == ["knee_length"]
        assert list(rep.touchdown.joint_names) == ["hip_pitch"]
        ahead = [p.positions[0] for p in res.touchdown.points]
        assert [p.positions[0] for p in rep.touchdown.points] == pytest.approx(
            [-a for a in ahead], abs=1e-9
        )
    finally:
        for name, (default, _) in TRAJECTORY_PARAMETERS.items():
            assert client.set_param(name, default) == (True, "")


def _fill(msg, values: dict):
    """Set a message's fields from a YAML mapping, as `ros2 service call` does."""
    import importlib
    import re

    types = msg.get_fields_and_field_types()
    for key, value in values.items():
        if isinstance(value, dict):
            _fill(getattr(msg, key), value)
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            pkg, name = re.match(r"sequence<(\w+)/(\w+)", types[key]).groups()
            cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
            setattr(msg, key, [_fill(cls(), v) for v in value])
        else:
            setattr(msg, key, type(getattr(msg, key))(value))
    return msg


def test_the_readme_service_call_is_answered_with_a_plan(active):
    """The README's `ros2 service call` line, sent as that command would."""
    client = active[0]
    text = (Path(__file__).parents[2] / "README.md").read_text()
    line = next(x for x in text.splitlines() if x.startswith("ros2 service call /plan "))
    _, _, _, service, srv_type, fields = line.split(" ", 5)
    assert (service, srv_type) == ("/plan", "aslip_planner_interfaces/srv/PlanStep")
    request = _fill(PlanStep.Request(), yaml.safe_load(fields.strip('"')))
    assert math.isnan(request.start[0].leg_setpoint)
    res = client.wait(client.plan.call_async(request), timeout=120)
    assert code_name(res) == "SUCCESS", res.message
    assert res.statistics.step_goal_height == pytest.approx(1.15)


def test_the_example_controller_follows_the_plan_it_is_answered(active):
    """examples/leg_controller.py against the running planner: an apex on
    apex_state, a plan call, and leg commands sampled from the answer."""
    from sensor_msgs.msg import JointState

    client = active[0]
    controller = load_example("leg_controller").LegController()
    commands = []
    listener = client.node.create_subscription(JointState, "leg_command", commands.append, 10)
    try:
        with spinning(controller):
            assert controller.plan.wait_for_service(timeout_sec=10)
            stamp = controller.get_clock().now().nanoseconds
            assert wait_until(lambda: client.pub_state.get_subscription_count() >= 1)
            client.pub_state.publish(client.apex(1.1, V, stamp_ns=stamp))
            assert wait_until(lambda: controller.follower is not None, timeout=60), (
                controller.last_code
            )
            assert controller.last_code == "SUCCESS"
            assert wait_until(lambda: len(commands) > 5)
            follower = controller.follower
            # Exact at the trajectory's points; within their range in between.
            for t, r in zip(follower.t, follower.r):
                assert follower.sample(t)[0] == pytest.approx(r, abs=1e-12)
            lo, hi = min(follower.r), max(follower.r)
            margin = 0.01 * (hi - lo)
            angles = follower.td_angle
            for msg in commands:
                assert msg.name == ["leg_setpoint", "leg_touchdown_angle"]
                assert lo - margin <= msg.position[0] <= hi + margin
                # The leg angle: the touchdown schedule's, its ends held.
                assert min(angles) - 1e-12 <= msg.position[1] <= max(angles) + 1e-12
            for t, angle in zip(follower.td_t, angles):
                assert follower.angle(t)[0] == pytest.approx(angle, abs=1e-12)
    finally:
        client.node.destroy_subscription(listener)


def test_the_example_controller_never_has_two_calls_in_flight(active):
    """Three apexes faster than the planner answers: the controller asks for
    the first, and for the latest of the others once that answer is in (the
    planner would answer a second call BUSY); it ends following the last."""
    client = active[0]
    controller = load_example("leg_controller").LegController()
    sent, overlapping = [], []
    call = controller.plan.call_async

    def counted(request):
        # Sent while the call before is unanswered?
        before = [f for f in sent_futures if not f.done()]
        overlapping.append(bool(before))
        sent.append(convert.stamp_to_ns(request.start[0].header.stamp))
        sent_futures.append(call(request))
        return sent_futures[-1]

    sent_futures = []

    controller.plan.call_async = counted
    with spinning(controller):
        assert controller.plan.wait_for_service(timeout_sec=10)
        assert wait_until(lambda: client.pub_state.get_subscription_count() >= 1)
        stamps = [40_000_000_000 + k * 1_000_000 for k in range(3)]
        for stamp in stamps:  # a wide step: solved cold, slower than 2 ms
            client.pub_state.publish(client.apex(1.0, 0.9 * V, stamp_ns=stamp))
        assert wait_until(lambda: len(sent) == 2 and all(f.done() for f in sent_futures), 120)
        assert wait_until(lambda: controller.answered is not None, timeout=10)
    assert overlapping == [False, False] and sent == [stamps[0], stamps[2]], sent
    assert controller.answered.nanoseconds == stamps[2] and controller.last_code == "SUCCESS"


def test_action_reports_progress_and_can_be_canceled(active):
    client, proc, _ = active
    assert client.action.wait_for_server(timeout_sec=10)
    goal = PlanStepAction.Goal(start=[WIDE[0]], goal=[WIDE[1]])
    feedback = []
    n_published = len(client.setpoints)
    handle = client.wait(client.action.send_goal_async(goal, feedback_callback=feedback.append))
    assert handle.accepted
    result = client.wait(handle.get_result_async()).result
    assert code_name(result) == "SUCCESS", result.message
    assert result.setpoint.points and result.statistics.robust
    # IPOPT's first iteration always reports; how many more do is the machine's.
    progress = [f.feedback.progress for f in feedback]
    assert progress and all(p.iteration >= 0 and p.elapsed >= 0 for p in progress)
    assert all(b.elapsed >= a.elapsed for a, b in zip(progress, progress[1:]))
    # Cancel once IPOPT reports progress: the goal ends CANCELED, nothing published
    # (counted once the result's own plan, published after it, has come).
    assert wait_until(lambda: len(client.setpoints) > n_published)
    n_before = len(client.setpoints)
    handle, _ = client.solving(*LONG2, method="robust")
    t0 = time.perf_counter()
    client.wait(handle.cancel_goal_async())
    wrapped = client.wait(handle.get_result_async())
    assert code_name(wrapped.result) == "CANCELED", wrapped.result.message
    assert time.perf_counter() - t0 < 5.0
    from action_msgs.msg import GoalStatus

    assert wrapped.status == GoalStatus.STATUS_CANCELED
    time.sleep(0.3)
    assert len(client.setpoints) == n_before
    assert code_name(client.call(*STEADY)) == "SUCCESS" and proc.poll() is None


def test_diagnostics_flow_with_solver_statistics(active):
    client, _, _ = active
    assert code_name(client.call(*STEADY)) == "SUCCESS"
    n = len(client.diagnostics)
    time.sleep(1.2)
    assert len(client.diagnostics) >= n + 2  # 2 Hz
    status, values = _diagnostics(client)
    assert status.name == "/aslip_planner: solver"
    assert {"active", "busy", "plans_ok", "plans_failed", "status", "latency"} <= values.keys()
    assert values["active"] == "True"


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
    if schema["kind"] == "action":
        from rclpy.action import get_action_server_names_and_types_by_node

        found = get_action_server_names_and_types_by_node(node, "aslip_planner", "/")
        return [name for name, _ in found if name == full]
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


def test_running_node_matches_msg_schemas(active):
    client, _, _ = active
    node = client.node
    schemas = [yaml.safe_load(p.read_text()) for p in sorted(SCHEMAS.glob("*.yaml"))]
    mine = [s for s in schemas if s["node"] == "aslip_planner"]
    assert {s["name"] for s in mine} >= {
        "apex_state",
        "goal",
        "plan",
        "plan_step",
        "setpoint_trajectory",
        "touchdown_schedule",
        "leg_trajectory",
        "plan_markers",
        "plan_path",
        "/diagnostics",
    }
    # The graph is discovered, not announced: wait until every endpoint is known.
    assert wait_until(lambda: _graph_has(node, mine), timeout=30), "endpoints not discovered"
    services = dict(node.get_service_names_and_types_by_node("aslip_planner", "/"))
    from rclpy.action import get_action_server_names_and_types_by_node

    actions = dict(get_action_server_names_and_types_by_node(node, "aslip_planner", "/"))
    for s in mine:
        full = s["name"] if s["name"].startswith("/") else "/" + s["name"]
        if s["kind"] in ("service", "action"):
            assert (services if s["kind"] == "service" else actions)[full] == [s["type"]]
            continue
        info = _endpoints(node, s)[0]
        assert info.topic_type == s["type"], full
        qos = info.qos_profile
        assert QOS_WORDS["reliability"][qos.reliability] == s["qos"]["reliability"], full
        assert QOS_WORDS["durability"][qos.durability] == s["qos"]["durability"], full


def _fields(cls, prefix=""):
    """Every field path of a generated type (a.b.c), nested messages expanded."""
    import importlib

    out = set()
    for name, kind in cls.get_fields_and_field_types().items():
        out.add(prefix + name)
        base = kind.split("<")[-1].rstrip(">").split(",")[0].split("[")[0]
        if "/" in base:
            pkg, typ = base.split("/")
            sub = getattr(importlib.import_module(f"{pkg}.msg"), typ)
            out |= _fields(sub, f"{prefix}{name}.")
    return out


def _type(type_name):
    import importlib

    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def test_msg_schemas_document_only_fields_that_exist():
    """Every documented field is a field of the type (request., response.,
    goal., result., feedback. prefixes for services and actions)."""
    parts = {
        "service": {"request": "Request", "response": "Response"},
        "action": {"goal": "Goal", "result": "Result", "feedback": "Feedback"},
    }
    import re

    for path in sorted(SCHEMAS.glob("*.yaml")):
        schema = yaml.safe_load(path.read_text())
        typ = _type(schema["type"])
        for text in schema.get("fields", {}):
            # "points[].positions[0]" -> "points.positions"; "status[].values x" -> "status.values"
            key = re.sub(r"\[[^\]]*\]", "", text.split(" ")[0])
            if schema["kind"] == "topic":
                assert key in _fields(typ), (path.name, key)
            else:
                head, rest = key.split(".", 1)
                assert rest in _fields(getattr(typ, parts[schema["kind"]][head])), (path.name, key)


def _latched_listener(client, cls, topic, out):
    from rclpy.qos import QoSProfile

    qos = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    return client.node.create_subscription(cls, topic, out.append, qos)


def _views_of(client, start, goal) -> tuple:
    """(answer, plan_markers, plan_path, leg_trajectory) of one plan call
    (start: stamped with an apex no other call of the module uses, so the
    views found are this answer's)."""
    from nav_msgs.msg import Path as PathMsg
    from trajectory_msgs.msg import JointTrajectory
    from visualization_msgs.msg import MarkerArray

    got = {"markers": [], "path": [], "leg": []}
    subs = [
        _latched_listener(client, MarkerArray, "plan_markers", got["markers"]),
        _latched_listener(client, PathMsg, "plan_path", got["path"]),
        _latched_listener(client, JointTrajectory, "leg_trajectory", got["leg"]),
    ]
    try:
        res = client.call(start, goal)
        assert code_name(res) == "SUCCESS", res.message
        stamp = res.apex_stamp

        def latest(kind):
            for msg in reversed(got[kind]):
                header = msg.markers[-1].header if kind == "markers" else msg.header
                if header.stamp == stamp:
                    return msg
            return None

        assert wait_until(lambda: all(latest(k) is not None for k in got), timeout=20)
        return res, latest("markers"), latest("path"), latest("leg")
    finally:
        for sub in subs:
            client.node.destroy_subscription(sub)


def test_the_answer_is_drawn_where_its_cases_go(active, tmp_path):
    """plan_markers and plan_path of an answer, in the request's frame, are
    the plan's cases: each foot on its case's ground, the leg at touchdown
    as long as the set point then and at the schedule's angle, every case at
    the goal apex above its own ground; and they render headless."""
    from visualization_msgs.msg import Marker

    from aslip_planner_ros.core.geometry import plan_geometry
    from aslip_planner_ros.tools.view_render import render_views

    client = active[0]
    # A stamp of its own: the latched views of earlier answers (stamped with
    # their apexes) are not this one's.
    start = client.apex(1.0, 0.9 * V, stamp_ns=61_000_000_000, frame="odom")
    goal = client.apex(1.15, 1.5 * V, frame="odom")
    res, markers, path, _ = _views_of(client, start, goal)
    # The same request solved here: the node's plan within IPOPT's tolerance
    # (its solve may have started from a recent solution).
    core = plan_step(PlannerConfig(), (1.0, 0.9), (1.15, 1.5))
    close = 1e-6  # [m], [rad]
    assert markers.markers[0].action == Marker.DELETEALL
    drawn = {(m.ns, m.id): m for m in markers.markers[1:]}
    assert len(drawn) == 7 * len(core.cases) == len(markers.markers) - 1
    assert {m.header.frame_id for m in markers.markers[1:]} == {"odom"}
    grounds = []
    for i, (case, g) in enumerate(zip(core.cases, plan_geometry(core))):
        body = drawn[("body_path", i)].points
        assert len(body) == len(g.x)
        assert max(abs(p.x - x) + abs(p.z - z) for p, x, z in zip(body, g.x, g.z)) < close
        (foot,) = drawn[("foot", i)].points
        ground = drawn[("ground", i)].points
        assert foot.z == pytest.approx(ground[0].z, abs=1e-12) == ground[1].z
        grounds.append(round(foot.z, 9))
        top, bottom = drawn[("leg_at_touchdown", i)].points
        r0_td = core.setpoint.evaluate(case.t_touchdown)[0]
        assert math.dist((top.x, top.z), (bottom.x, bottom.z)) == pytest.approx(r0_td, abs=close)
        angle = math.atan2(bottom.x - top.x, top.z - bottom.z)  # foot ahead: positive
        assert angle == pytest.approx(float(core.touchdown.angle(case.t_touchdown)), abs=close)
        (apex,) = drawn[("goal_apex", i)].points
        assert apex.z - foot.z == pytest.approx(1.15, abs=close)
    assert sorted(grounds) == [-0.1, -0.05, 0.0, 0.05, 0.1]
    # The nominal path once per instant (a phase starts where the one before ends).
    once = [k for k, t in enumerate(core.nominal.time) if k == 0 or t != core.nominal.time[k - 1]]
    assert path.header.frame_id == "odom" and len(path.poses) == len(once)
    stamps = [convert.stamp_to_ns(p.header.stamp) for p in path.poses]
    assert stamps[0] == convert.stamp_to_ns(res.apex_stamp) and all(
        b > a for a, b in zip(stamps, stamps[1:])
    )
    nominal = drawn[("body_path", 0)].points
    gap = [
        abs(p.pose.position.x - nominal[k].x) + abs(p.pose.position.z - nominal[k].z)
        for p, k in zip(path.poses, once)
    ]
    assert max(gap) < 1e-12
    assert path.poses[0].pose.position.z == pytest.approx(1.0)
    render_views(markers, path, tmp_path / "views.png", "a wide step")
    assert (tmp_path / "views.png").stat().st_size > 10_000


def test_leg_trajectory_meets_the_trajectory_controllers_rules(active):
    """leg_trajectory names both joints on one time base, is what the shipped
    joint_trajectory_controller config takes (test/jtc_rules.py), carries
    the two published trajectories exactly at their points and the plan
    between them (the controller's cubic spline through its positions and
    velocities); a message that breaks a rule is caught."""
    import copy

    from scipy.interpolate import CubicHermiteSpline

    from .jtc_rules import rejections

    client = active[0]
    now = time.time_ns()  # the node runs on the system clock
    start, goal = client.apex(1.0, 0.9 * V, stamp_ns=now), client.apex(1.15, 1.5 * V)
    res, _, _, leg = _views_of(client, start, goal)
    shipped = SCHEMAS.parent / "config" / "leg_trajectory_controller.yaml"
    shipped = yaml.safe_load(shipped.read_text())
    params = shipped["leg_trajectory_controller"]["ros__parameters"]
    defaults = [TRAJECTORY_PARAMETERS[k][0] for k in ("setpoint_joint", "touchdown_joint")]
    assert params["joints"] == defaults == list(leg.joint_names)
    assert set(params["command_interfaces"]) <= {"position", "velocity"}
    t = [convert.duration_to_seconds(p.time_from_start) for p in leg.points]
    # On the start apex's time base: taken by the controller from the apex to
    # the step's end, refused after it. (Whether an answer comes within its
    # step is the machine's speed: the clocked tests count late answers.)
    assert convert.stamp_to_ns(leg.header.stamp) == now
    end_ns = now + int(t[-1] * 1e9)
    assert rejections(leg, params, now) == [] and rejections(leg, params, end_ns) == []
    assert rejections(leg, params, end_ns + 10**6) == ["ends in the past"]
    at = {round(ti, 9): p for ti, p in zip(t, leg.points)}
    for p in res.setpoint.points:
        q = at[round(convert.duration_to_seconds(p.time_from_start), 9)]
        assert (q.positions[0], q.velocities[0]) == (p.positions[0], p.velocities[0])
    for p in res.touchdown.points:
        q = at[round(convert.duration_to_seconds(p.time_from_start), 9)]
        assert q.positions[1] == pytest.approx(p.positions[0], abs=1e-12)
    core = plan_step(PlannerConfig(), (1.0, 0.9), (1.15, 1.5))
    mid = [(a + b) / 2 for a, b in zip(t, t[1:])]
    for joint, want in (
        (0, core.setpoint.evaluate([UNITS.from_si(m, "time") for m in mid])[0]),
        (1, core.touchdown.angle([UNITS.from_si(m, "time") for m in mid])),
    ):
        spline = CubicHermiteSpline(
            t, [p.positions[joint] for p in leg.points], [p.velocities[joint] for p in leg.points]
        )
        assert max(abs(spline(mid) - want)) < 1e-6, joint  # two solves: IPOPT's tolerance
    broken = copy.deepcopy(leg)
    broken.joint_names = [defaults[0]]
    assert any("not every joint" in r for r in rejections(broken, params, now))
    broken = copy.deepcopy(leg)
    broken.points[-1].velocities = [0.1, 0.0]
    assert any("not at rest" in r for r in rejections(broken, params, now))
    broken = copy.deepcopy(leg)
    broken.points[1].time_from_start = broken.points[0].time_from_start
    assert any("not after" in r for r in rejections(broken, params, now))
