"""Steps prepared a step ahead, against the real planner node (prepare_next,
its default): the next step is solved while the robot runs this one, a
request that meets the prediction gets it at once, one that misses it is
solved for itself, and a new goal prepares again."""

from __future__ import annotations

import copy
import math
import time
from types import SimpleNamespace

import pytest

pytestmark = pytest.mark.ros  # needs ROS 2: pytest -m "not ros" runs the core alone

pytest.importorskip("rclpy")

import rclpy  # noqa: E402

from aslip_planner_ros.core.model import Units  # noqa: E402
from aslip_planner_ros.core.simulate import simulate  # noqa: E402
from aslip_planner_ros.node import convert  # noqa: E402

from .ros_harness import (  # noqa: E402
    PlannerClient,
    code_name,
    domain_for_tests,
    init_client,
    load_example,
    spinning,
    start_node,
    stop,
    wait_until,
)

V = math.sqrt(9.81)


def _apex(height, speed, stamp_ns, leg):
    msg = PlannerClient.apex(height, speed, stamp_ns)
    msg.leg_setpoint, msg.leg_setpoint_rate = leg
    return msg


def _held_leg(res) -> tuple:
    """The leg state the answered set point holds at the next apex [m, m/s]."""
    last = res.setpoint.points[-1]
    return last.positions[0], last.velocities[0]


@pytest.fixture(scope="module")
def planner(tmp_path_factory):
    init_client(domain_for_tests(70))
    log = tmp_path_factory.mktemp("prepared") / "planner.log"
    proc = start_node("planner_node", {"autostart": True}, log)
    client = PlannerClient("aslip_prepare_client")
    assert client.plan.wait_for_service(timeout_sec=30), log.read_text()
    assert wait_until(lambda: client.state() == "active", timeout=180), log.read_text()
    yield client, proc, log
    client.close()
    rclpy.try_shutdown()
    assert stop(proc) == 0, log.read_text()[-3000:]


def test_the_first_call_of_the_quick_start_answers_a_plan(planner):
    """Default parameters (time_budget 0: the touchdown deadline): a request
    without a leg state (no plan is in force, nothing can land late) has no
    deadline, so a cold robust step is answered, not TIMEOUT."""
    client, _, _ = planner
    res = client.call(PlannerClient.apex(1.1, 1.0 * V), PlannerClient.apex(1.1, 1.0 * V))
    assert code_name(res) == "SUCCESS", res.message
    assert res.statistics.robust and res.statistics.time_budget < 0


def test_the_next_step_is_prepared_and_answered_at_once(planner):
    client, proc, log = planner
    goal = PlannerClient.apex(1.1, 1.1 * V)
    # A cold first step from a moving leg outlasts the touchdown deadline: no budget.
    first = client.call(_apex(1.1, 1.0 * V, 5_000_000_000, (0.9, 0.0)), goal, time_budget=[-1.0])
    assert code_name(first) == "SUCCESS", first.message
    s = first.statistics
    # Solved for the request (anything prepared after the test before starts
    # from another leg state).
    assert s.source in ("planned", "replanned"), first.message
    assert abs(first.setpoint.points[-1].velocities[0]) < 1e-12  # the apex hold
    leg = _held_leg(first)
    time.sleep(3.0)  # the next step is solved meanwhile
    # The robot reaches the apex the plan predicts, with the leg it holds.
    nxt = _apex(s.step_goal_height, s.step_goal_speed, 6_000_000_000, leg)
    t0 = time.perf_counter()
    second = client.call(nxt, goal)  # the default budget: the touchdown deadline
    took = time.perf_counter() - t0
    assert code_name(second) == "SUCCESS", second.message
    s2 = second.statistics
    assert s2.source == "prepared" and "prepared" in second.message, second.message
    assert abs(s2.prediction_height_error) < 1e-4 and abs(s2.prediction_speed_error) < 1e-4
    assert abs(s2.prediction_leg_error) < 1e-9
    assert second.apex_stamp.sec == 6 and second.setpoint.header.stamp.sec == 6
    assert second.setpoint.points[0].positions[0] == pytest.approx(leg[0], abs=1e-9)
    assert took < 1.0, took  # no solve in the answer (a solve is 50 ms or more)
    # The step it answered was published on prepared_step before, after the
    # first answer, for a robot whose answer is late or lost: the same plan.
    after_first = [m for m in client.prepared if m.follows == first.apex_stamp]
    assert after_first, [m.follows for m in client.prepared]
    ran = after_first[-1]
    assert ran.statistics.source == "prepared" and ran.statistics.robust
    assert (ran.start.height, ran.start.speed) == pytest.approx(
        (s.step_goal_height, s.step_goal_speed), abs=1e-4
    )
    assert (ran.start.leg_setpoint, ran.start.leg_setpoint_rate) == pytest.approx(leg, abs=1e-9)
    assert (ran.goal.height, ran.goal.speed) == pytest.approx((goal.height, goal.speed))
    assert (ran.height_tolerance, ran.speed_tolerance) == pytest.approx((0.05, 0.05 * V))
    # Stamped with the predicted time of its apex: the first's, a step later.
    assert 5.2 < ran.header.stamp.sec + 1e-9 * ran.header.stamp.nanosec < 6.5
    assert ran.setpoint.header.stamp.sec == 0 and ran.setpoint.header.stamp.nanosec == 0
    assert [p.positions[0] for p in ran.setpoint.points] == [
        p.positions[0] for p in second.setpoint.points
    ]
    assert [p.positions[0] for p in ran.touchdown.points] == [
        p.positions[0] for p in second.touchdown.points
    ]
    # After the second answer, the step after it (when solved) follows it.
    assert wait_until(lambda: client.prepared[-1].follows == second.apex_stamp, timeout=30), [
        m.follows for m in client.prepared
    ]
    # An apex 2 cm off the prediction: solved for the request, warm.
    s3 = second.statistics
    off = _apex(s3.step_goal_height + 0.02, s3.step_goal_speed, 7_000_000_000, _held_leg(second))
    time.sleep(3.0)
    third = client.call(off, goal, time_budget=[-1.0])
    assert code_name(third) == "SUCCESS", third.message
    t = third.statistics
    assert t.source == "replanned" and t.warm_start, third.message
    assert t.prediction_height_error == pytest.approx(0.02, abs=1e-3)
    # An estimate 4 mm and 0.02 m/s off the prediction (estimate noise): the
    # step prepared meanwhile, with its matrix factorised, answers it by chord
    # steps (a solution to tol, as any other).
    time.sleep(3.0)
    h, v = t.step_goal_height + 0.004, t.step_goal_speed + 0.02
    noisy = client.call(_apex(h, v, 7_500_000_000, _held_leg(third)), goal, time_budget=[-1.0])
    assert code_name(noisy) == "SUCCESS", noisy.message
    n = noisy.statistics
    assert n.source == "replanned" and n.solver_status == "Chord_Solved", noisy.message
    assert n.prediction_speed_error == pytest.approx(0.02, abs=1e-3) and n.robust
    third, t = noisy, n  # the goal change below goes on from this step
    # A new goal after the answer: the step is prepared towards it.
    new_goal = PlannerClient.apex(1.1, 1.2 * V)
    client.pub_goal.publish(new_goal)
    time.sleep(3.0)
    after = _apex(t.step_goal_height, t.step_goal_speed, 8_000_000_000, _held_leg(third))
    fourth = client.call(after, new_goal)
    assert code_name(fourth) == "SUCCESS" and fourth.statistics.source == "prepared", fourth.message
    assert fourth.statistics.step_goal_speed == pytest.approx(1.2 * V, abs=1e-6)
    assert proc.poll() is None


def _prepared_steps(client) -> int:
    n = len(client.diagnostics)
    assert wait_until(lambda: len(client.diagnostics) > n, timeout=5)
    values = {kv.key: kv.value for kv in client.diagnostics[-1].status[0].values}
    return int(values["prepared_steps"])


def test_two_steps_are_kept_prepared(planner):
    """prepare_ahead (default 2): the step after the next one is solved from
    the apex the next one predicts, as soon as that is solved, so two steps
    are ready and both answer at once when their requests come one right
    after the other. Set to 1 (a live parameter), only the next step is kept.
    (A goal two steps away: the step that holds a goal reached is its own next
    step, so once there one step is prepared.)"""
    client, proc, log = planner
    goal = PlannerClient.apex(1.1, 1.4 * V)
    first = client.call(_apex(1.1, 0.6 * V, 9_000_000_000, (0.9, 0.0)), goal, time_budget=[-1.0])
    assert code_name(first) == "SUCCESS", first.message
    assert first.statistics.steps_to_goal == 2, first.message
    assert wait_until(lambda: _prepared_steps(client) == 2, timeout=20), log.read_text()[-2000:]

    def next_call(res, sec):
        s = res.statistics
        start = _apex(s.step_goal_height, s.step_goal_speed, sec * 10**9, _held_leg(res))
        res = client.call(start, goal)
        assert code_name(res) == "SUCCESS" and res.statistics.source == "prepared", res.message
        return res

    res = next_call(next_call(first, 10), 11)  # the second with no time to solve before it
    assert client.set_param("prepare_ahead", 1)[0]
    try:
        time.sleep(1.0)  # the next step is solved (the one after it no longer)
        res = next_call(res, 12)
        time.sleep(2.0)
        assert _prepared_steps(client) == 1
    finally:
        assert client.set_param("prepare_ahead", 2)[0]
    assert proc.poll() is None


def test_a_request_not_planned_in_time_gets_the_step_prepared_for_its_apex(planner):
    """A robot near the apex the last plan predicts asks for a goal whose plan
    is not ready within the budget (here one that no robust plan reaches, so
    on any machine): it is answered the robust step prepared towards the goal
    before (source interim, the goal it plans to in step_goal_*), not
    TIMEOUT, and not a minimum-effort stand-in although the call allows one;
    also where the goal came as a message first, and where the apex estimate
    is off the prediction within the interim tolerance, not beyond it.

    Every start here is within step_bounds of far, so the planner asks one
    step first, and that one-step problem is infeasible (IPOPT's restoration
    takes seconds on it) before any split: a start farther from far is split
    at once, and the split's first step, warm from steps kept before, can be
    solved within the budget on a fast machine."""
    client, proc, log = planner
    goal = PlannerClient.apex(1.0, 1.5 * V)
    first = client.call(_apex(1.0, 1.5 * V, 13_000_000_000, (0.9, 0.0)), goal, time_budget=[-1.0])
    assert code_name(first) == "SUCCESS", first.message
    assert wait_until(lambda: _prepared_steps(client) >= 1, timeout=30), log.read_text()[-2000:]
    s = first.statistics
    start = _apex(s.step_goal_height, s.step_goal_speed, 14_000_000_000, _held_leg(first))
    far = PlannerClient.apex(1.15, 2.1 * V)  # test_faults' LONG: no robust step reaches it
    n_before = len(client.setpoints)
    t0 = time.perf_counter()
    res = client.call(start, far, time_budget=[0.3], fallback="min_effort")
    took = time.perf_counter() - t0
    assert code_name(res) == "SUCCESS", res.message
    st = res.statistics
    assert st.source == "interim" and "interim" in res.message and "TIMEOUT" in res.message
    assert st.robust and not st.fallback and st.method == "robust"
    assert st.step_goal_height == pytest.approx(1.0, abs=1e-6)
    assert st.step_goal_speed == pytest.approx(1.5 * V, abs=1e-6)
    assert st.steps_to_goal >= 2
    assert abs(st.prediction_height_error) < 1e-4 and abs(st.prediction_leg_error) < 1e-9
    assert res.setpoint.points[0].positions[0] == pytest.approx(_held_leg(first)[0], abs=1e-9)
    assert res.apex_stamp.sec == 14 and took < 0.3 + 0.5, took
    assert wait_until(lambda: len(client.setpoints) > n_before)  # published as any answer
    # The goal published before the apex: the step is prepared again towards
    # it, and the one towards the goal before is kept for the request.
    second = client.call(_apex(1.0, 1.5 * V, 15_000_000_000, (0.9, 0.0)), goal, time_budget=[-1.0])
    assert code_name(second) == "SUCCESS", second.message
    assert wait_until(lambda: _prepared_steps(client) >= 1, timeout=30), log.read_text()[-2000:]
    client.pub_goal.publish(far)
    time.sleep(0.5)  # the goal message reaches the node before the request
    s = second.statistics
    start = _apex(s.step_goal_height, s.step_goal_speed, 16_000_000_000, _held_leg(second))
    res = client.call(start, far, time_budget=[0.3])
    assert code_name(res) == "SUCCESS" and res.statistics.source == "interim", res.message
    assert res.statistics.step_goal_speed == pytest.approx(1.5 * V, abs=1e-6)
    # An apex estimate off the prediction (1 cm, 5 cm/s: noise, not the 5 mm /
    # 1 mm/s a prepared answer takes), the leg state as held: still interim.
    # (Faster, not slower: a slower start is over step_bounds from far.)
    third = client.call(_apex(1.0, 1.5 * V, 17_000_000_000, (0.9, 0.0)), goal, time_budget=[-1.0])
    assert code_name(third) == "SUCCESS", third.message
    assert wait_until(lambda: _prepared_steps(client) >= 1, timeout=30), log.read_text()[-2000:]
    s = third.statistics
    noisy = _apex(
        s.step_goal_height + 0.01, s.step_goal_speed + 0.05, 18_000_000_000, _held_leg(third)
    )
    res = client.call(noisy, far, time_budget=[0.3])
    assert code_name(res) == "SUCCESS" and res.statistics.source == "interim", res.message
    assert res.statistics.prediction_height_error == pytest.approx(0.01, abs=1e-4)
    assert res.statistics.prediction_speed_error == pytest.approx(0.05, abs=1e-4)

    # The step after it is prepared from where the interim plan runs to from
    # that apex (a simulation, beside the executor): published after this
    # answer, it starts where the start's error takes the robot, not at the
    # interim plan's goal: where an independent simulation of the answer's
    # own trajectories from that apex goes (sampled trajectories: within
    # 2 mm, 5 mm/s), which is farther from the goal than that.
    def after_noisy():
        return [m for m in client.prepared if m.follows.sec == 18]

    assert wait_until(after_noisy, timeout=30), log.read_text()[-2000:]
    nxt = after_noisy()[-1].start
    goal_h, goal_v = res.statistics.step_goal_height, res.statistics.step_goal_speed
    interim = convert.plan_from_messages(
        res.setpoint,
        res.touchdown,
        Units(),
        (s.step_goal_height, s.step_goal_speed / V),
        (goal_h, goal_v / V),
    )
    run = simulate(interim, 0.0, start_error=(0.01, 0.05 / V))
    assert run.success, run.reason
    missed = (run.apex_height - goal_h, run.apex_speed * V - goal_v)
    assert abs(missed[0]) > 0.005 or abs(missed[1]) > 0.02, missed
    assert nxt.height == pytest.approx(run.apex_height, abs=2e-3), nxt
    assert nxt.speed == pytest.approx(run.apex_speed * V, abs=5e-3), nxt
    # Beyond the interim tolerance (10 cm): no interim, the failure as it is.
    fourth = client.call(_apex(1.0, 1.5 * V, 19_000_000_000, (0.9, 0.0)), goal, time_budget=[-1.0])
    assert code_name(fourth) == "SUCCESS", fourth.message
    assert wait_until(lambda: _prepared_steps(client) >= 1, timeout=30), log.read_text()[-2000:]
    s = fourth.statistics
    off = _apex(s.step_goal_height + 0.1, s.step_goal_speed, 20_000_000_000, _held_leg(fourth))
    res = client.call(off, far, time_budget=[0.3])
    assert code_name(res) == "TIMEOUT", res.message
    assert proc.poll() is None


def test_the_example_controller_runs_the_prepared_step_when_no_answer_comes(planner):
    """examples/leg_controller.py: an apex, its answer followed; at the next
    apex the request is lost (a client no server answers), and the controller
    runs the step the planner published on prepared_step after that answer,
    from the apex, starting where the answered plan holds the leg."""
    from aslip_planner_interfaces.srv import PlanStep
    from rclpy.duration import Duration
    from rclpy.time import Time

    client, proc, _ = planner
    controller = load_example("leg_controller").LegController()
    lost = controller.create_client(PlanStep, "plan_lost_on_the_way")  # no server
    with spinning(controller):
        assert controller.plan.wait_for_service(timeout_sec=10)
        assert wait_until(lambda: client.pub_state.get_subscription_count() >= 2)
        stamp = 30_000_000_000
        client.pub_state.publish(PlannerClient.apex(1.1, V, stamp_ns=stamp))
        assert wait_until(lambda: controller.follower is not None, timeout=60), controller.last_code
        assert controller.last_code == "SUCCESS" and controller.origin.nanoseconds == stamp
        answered = controller.follower
        assert wait_until(
            lambda: (
                controller.prepared is not None
                and Time.from_msg(controller.prepared.follows) == controller.origin
            ),
            timeout=60,
        )
        published = controller.prepared
        prepared = [p.positions[0] for p in published.setpoint.points]
        controller.plan = lost
        nxt = stamp + 700_000_000
        client.pub_state.publish(PlannerClient.apex(1.1, V, stamp_ns=nxt))
        assert wait_until(lambda: controller.origin.nanoseconds == nxt, timeout=10)
        assert controller.follower is not answered and controller.follower.r == prepared
        held = answered.sample(answered.t[-1])[0]
        assert controller.follower.sample(0.0)[0] == pytest.approx(held, abs=1e-9)
        # A step published for this apex after it (after the same answer: the
        # planner's answer there, where another step was published) takes
        # over as an answer does: before the running step's touchdown, not
        # after it (the clock is past these stamps' touchdown).
        running, until = controller.follower, controller.takeover_until
        after = copy.deepcopy(published)
        for point in after.setpoint.points:
            point.positions = [point.positions[0] + 1e-3]
        controller.on_prepared(after)
        assert controller.follower is running
        controller.takeover_until = controller.get_clock().now() + Duration(seconds=60.0)
        controller.on_prepared(after)
        assert controller.follower is not running and controller.origin.nanoseconds == nxt
        assert controller.follower.r == pytest.approx([r + 1e-3 for r in prepared], abs=1e-12)
        controller.takeover_until = until
        # An answer for this apex after the prepared step's earliest touchdown
        # is dropped (the step runs on through its stance); before it, taken.
        running = controller.follower
        late = PlanStep.Response(error_code=PlanStep.Response.SUCCESS)
        late.apex_stamp = Time(nanoseconds=nxt).to_msg()
        late.setpoint = controller.prepared.setpoint
        assert controller.takeover_until is not None
        controller.on_answer(SimpleNamespace(result=lambda: late))
        assert controller.follower is running
        controller.takeover_until = controller.get_clock().now() + Duration(seconds=60.0)
        controller.on_answer(SimpleNamespace(result=lambda: late))
        assert controller.follower is not running and controller.origin.nanoseconds == nxt
    assert proc.poll() is None
