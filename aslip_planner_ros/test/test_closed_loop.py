"""The closed loop across processes: planner, simulator and recorder on
loopback DDS; the bag reads back and its plans are the core's plans."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.ros  # needs ROS 2: pytest -m "not ros" runs the core alone

pytest.importorskip("rclpy")
pytest.importorskip("rosbags")

from aslip_planner_ros.core.config import PlannerConfig  # noqa: E402
from aslip_planner_ros.core.model import Units  # noqa: E402
from aslip_planner_ros.core.solve.solver import plan_step  # noqa: E402
from aslip_planner_ros.node import convert  # noqa: E402
from aslip_planner_ros.node.recorder_node import TOPICS  # noqa: E402
from aslip_planner_ros.tools.bag_report import read_bag, setpoint_jumps, step_rows  # noqa: E402
from aslip_planner_ros.tools.closed_loop import run_closed_loop  # noqa: E402

from .ros_harness import domain_for_tests  # noqa: E402

SIM = {"steps": 20, "bump_mode": "uniform", "bump_range": [-0.1, 0.1], "seed": 3}
UNITS = Units()
V = math.sqrt(9.81)


@pytest.fixture(scope="module")
def loops(tmp_path_factory):
    out = {}
    for k, method in enumerate(("robust", "min_effort")):
        folder = tmp_path_factory.mktemp(method)
        # Each plan solved for its request, so the bag's plans are the core's
        # (steps prepared ahead: test_clocked_loop_with_preparation_is_never_late).
        planner = {"method": method, "prepare_next": False}
        out[method] = run_closed_loop(
            folder, planner, SIM, domain=domain_for_tests(10 + k), timeout=600
        )
    return out


def _logs(res, chars=1500) -> str:
    return "\n".join(
        f"--- {f.name}\n{f.read_text()[-chars:]}" for f in sorted(res.logs.glob("*.log"))
    )


def _nondim_errors(steps):
    h = [abs(s.apex_height_error_m) / UNITS.leg_length for s in steps if s.success]
    v = [abs(s.apex_speed_error_mps) / UNITS.speed for s in steps if s.success]
    return np.array(h), np.array(v)


def test_robust_loop_runs_twenty_disturbed_steps_without_a_fall(loops):
    res = loops["robust"]
    assert res.exit_code == 0, _logs(res)
    assert len(res.steps) == 20 and all(s.success for s in res.steps)
    offsets = [s.offset_m for s in res.steps]
    assert max(offsets) > 0.05 and min(offsets) < -0.05  # the ground really moved
    h, v = _nondim_errors(res.steps)
    assert h.max() < 1e-3 and v.max() < 1e-3


def test_min_effort_loop_on_the_same_ground_is_worse(loops):
    rob, me = loops["robust"], loops["min_effort"]
    assert me.steps, "the minimum-effort run reported nothing"
    assert me.exit_code in (0, 1), _logs(me)  # all steps run, or a fall; never a planning error
    n = len(me.steps)
    assert [s.offset_m for s in me.steps] == [s.offset_m for s in rob.steps][:n]
    fell = me.exit_code == 1
    h_me, _ = _nondim_errors(me.steps)
    h_rob, _ = _nondim_errors(rob.steps)
    # Either it falls, or its apex errors are far larger than the robust ones.
    assert fell or h_me.mean() > 10 * h_rob.mean()


def test_bag_has_every_topic_and_its_plans_are_the_core_plans(loops):
    res = loops["robust"]
    contents = read_bag(res.bag)
    for topic in TOPICS:
        name = topic if topic.startswith("/") else f"/{topic}"  # the root namespace
        if topic == "prepared_step":  # prepare_next false here: nothing is prepared
            assert contents.topics.get(name, 0) == 0
            continue
        assert contents.topics.get(name, 0) > 0, name
    # One plan per apex, stamped with it.
    apex_stamps = {stamp for stamp, _ in contents.apex_states}
    assert len(apex_stamps) == 20
    assert {stamp for stamp, _ in contents.setpoints} == apex_stamps
    states = dict(contents.apex_states)
    goals = dict(contents.goals)
    for stamp, msg in sorted(contents.setpoints, key=lambda sm: sm[0])[:3]:
        st, gl = states[stamp], goals[stamp]
        start = (st.height, st.speed / V)
        goal = (gl.height, gl.speed / V)
        # The first apex carries no leg state (NaN: free); the later ones the actuator's.
        leg = None if math.isnan(st.leg_setpoint) else (st.leg_setpoint, st.leg_setpoint_rate / V)
        assert (leg is None) == (stamp == min(states))
        core = plan_step(PlannerConfig(), start, goal, leg=leg)
        expect = convert.setpoint_message(core, UNITS, stamp)
        got_r = [p.positions[0] for p in msg.points]
        want_r = [p.positions[0] for p in expect.points]
        assert len(got_r) == len(want_r)
        assert np.max(np.abs(np.array(got_r) - want_r)) < 1e-9
    rows = step_rows(contents)
    assert [r["step"] for r in rows] == list(range(20))
    assert all(r["solve_time_s"] > 0 for r in rows)


def test_bag_report_command(loops):
    res = loops["robust"]
    plot = res.bag.parent / "report.png"
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "aslip_planner_ros.cli",
            "bag-report",
            str(res.bag),
            "--plot",
            str(plot),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "falls 0" in out.stdout and plot.stat().st_size > 10_000


def test_soak_of_150_steps_changes_speed_on_mixed_terrain_without_a_fall(tmp_path):
    # The 1,000-step soak (bench/soak.py) cut to 150 steps: goal speeds 0.6 ->
    # 1.4 -> 0.6 -> 1.0 -> 0.6 -> 1.4 sqrt(g l0) (25 steps each) over stairs
    # and ramps with bumps, warm-started from a small gait library, recorded.
    from aslip_planner_ros.studies.soak import SEGMENT, build_soak_library, run_soak

    lib = build_soak_library(tmp_path / "lib.npz", heights=(1.1,), speeds=(0.6, 1.0, 1.4))
    fig = run_soak(tmp_path / "soak", 150, lib, domain=domain_for_tests(20))
    assert fig.steps == 150 and fig.falls == 0 and fig.planning_failures == 0, fig.lines()
    assert fig.height_error_max < 1e-3 and fig.speed_error_max < 1e-3, fig.lines()
    speed = [r.apex_speed_mps / V for r in fig.records]
    # 0.6 -> 1.4 and back: each change is beyond one step, so the planner split it.
    assert speed[2 * SEGMENT - 1] == pytest.approx(1.4, abs=1e-3)
    assert speed[3 * SEGMENT - 1] == pytest.approx(0.6, abs=1e-3)
    assert fig.split_steps >= 3
    grounds = [r.ground_m for r in fig.records]
    assert max(grounds) > 0.2 and max(abs(r.offset_m) for r in fig.records) > 0.05
    rows = step_rows(read_bag(tmp_path / "soak" / "run" / "bag"))
    assert len(rows) == 150 and all(r["success"] for r in rows)
    assert all(math.isfinite(v) for pair in fig.memory_mb.values() for v in pair)


def test_the_simulated_ground_can_be_compliant(tmp_path):
    # The true ground of step 0 is rigid, of step 1 a spring-damper twice as
    # stiff as the leg (cycled): the plan, made for rigid ground, misses its
    # apex there by far more than on rigid ground.
    sim = {"steps": 2, "bump_mode": "none", "ground_stiffness": [0.0, 40.0]}
    sim["ground_damping"] = 1.0
    planner = {"method": "robust", "prepare_next": False}  # no warm-start solvers to build
    res = run_closed_loop(tmp_path / "run", planner, sim, domain=domain_for_tests(40), timeout=300)
    assert res.exit_code in (0, 1), _logs(res)
    rigid, soft = res.steps
    assert rigid.ground_stiffness is None and soft.ground_stiffness == 40.0
    assert abs(rigid.apex_height_error_m) < 1e-3
    assert not soft.success or abs(soft.apex_height_error_m) > 1e-2


def test_a_planning_failure_is_reported_and_keeps_the_steps_before_it(tmp_path):
    # A goal the planner must refuse: the run stops with exit 2, and the
    # summary names the step, its ground offset and the planner's error code.
    sim = {**SIM, "steps": 3, "goal_height": 5.0}
    planner = {"method": "min_effort", "prepare_next": False, "warm_up": False}  # nothing solves
    res = run_closed_loop(tmp_path / "run", planner, sim, domain=domain_for_tests(30), timeout=300)
    assert res.exit_code == 2, _logs(res)
    (rec,) = res.steps
    assert rec.step == 0 and rec.success is False and rec.reason == "planning_failed"
    assert rec.planning_error.startswith("INVALID_GOAL")
    assert -0.1 <= rec.offset_m <= 0.1
    rows = step_rows(read_bag(res.bag))
    assert [r["reason"] for r in rows] == ["planning_failed"]


def test_bag_keeps_qos_distro_and_type_definitions(loops):
    """The bag replays as recorded and reads without this package: offered
    QoS per topic (latched plans stay latched), the distribution, and the
    definitions of every type, this package's own included."""
    import yaml
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    bag = loops["robust"].bag
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["ros_distro"] == "jazzy"
    qos = {
        t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"][0]
        for t in meta["topics_with_message_count"]
    }
    for topic in ("/setpoint_trajectory", "/touchdown_schedule"):
        assert qos[topic]["durability"] == "transient_local" and qos[topic]["depth"] == 1
        assert qos[topic]["reliability"] == "reliable"
    assert qos["/apex_state"]["durability"] == "volatile"
    with Reader(bag) as reader:
        defs = {c.topic: c.msgdef for c in reader.connections}
    assert "PlanStatistics planner" in defs["/sim/step_result"].data
    assert "MSG: aslip_planner_interfaces/PlanStatistics" in defs["/sim/step_result"].data
    # A typestore with the standard Jazzy types only: the rest comes from the bag.
    store = get_typestore(Stores.ROS2_JAZZY)
    assert "aslip_planner_interfaces/msg/StepResult" not in store.fielddefs
    with AnyReader([bag], default_typestore=store) as reader:
        conns = [c for c in reader.connections if c.topic in ("/sim/step_result", "/apex_state")]
        msgs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(conns)]
    steps = [m for m in msgs if hasattr(m, "planner")]
    assert len(steps) == 20 and all(m.planner.robust for m in steps)
    assert all(m.header.frame_id == "map" for m in msgs if hasattr(m, "vertical_speed"))


def test_the_set_point_is_continuous_across_replans(loops):
    """Each plan starts from the actuator's state at its apex (the previous
    plan evaluated there), so a controller tracking the published set point
    never gets a step: jump below 1e-6 m and 1e-6 m/s at every re-plan."""
    contents = read_bag(loops["robust"].bag)
    assert len(contents.setpoints) == 20
    jumps = setpoint_jumps(contents)
    assert jumps.shape == (19, 2)
    dr, dv = jumps.max(axis=0)
    assert dr < 1e-6 and dv < 1e-6, (dr, dv)


def test_combined_cases_on_mixed_ground_with_soft_patches(tmp_path):
    """Steps, ramps and soft patches (studies/mixed_ground.py): the planner with the
    combined case set does not fall and misses its apexes on soft ground by
    less than the height-only planner (bench/mixed_ground.py: 200 steps)."""
    from aslip_planner_ros.studies import mixed_ground

    steps = 7  # one cycle of the soft-patch pattern: each soft ground once
    got = {}
    for k, case_set in enumerate(("height", "height+impedance")):
        # Waiting mode: the solvers are built as the steps need them.
        domain = domain_for_tests(50 + k)
        res = mixed_ground.run(tmp_path / case_set, case_set, steps, domain, warm_up=False)
        assert res.exit_code in (0, 1), _logs(res)
        got[case_set] = mixed_ground.summary(res.steps)
    height, combined = got["height"], got["height+impedance"]
    assert combined["steps"] == steps and combined["falls"] == 0, combined
    assert combined["planning_failures"] == 0 and combined["soft_steps"] == 3
    assert height["falls"] > 0 or combined["soft_median"] < height["soft_median"], got
    assert combined["rigid_max"] < 1e-2, combined


def test_a_policy_plan_is_served_published_and_applied_on_soft_ground(tmp_path):
    """The planner serves method robust_feedback (soft-ground cases at twice
    the leg's stiffness) and publishes its stance feedback on
    setpoint_policy beside the set point; the simulator applies it from its
    simulated leg on that ground and meets the goal within the policy's band
    (5e-3) and the collocation's error, where the same feed-forward run open
    loop misses it by far."""
    from aslip_planner_ros.core.model import Ground, ModelParams
    from aslip_planner_ros.core.simulate import apex_error, simulate

    planner = {
        "method": "robust_feedback",
        "case_set": "height+impedance",
        "ground_stiffness_ratios": [2.0],
        "prepare_next": False,
        "warm_up": False,
    }
    model = ModelParams()
    soft = Ground(2.0 * model.stiffness, model.damping)
    sim = {"steps": 1, "bump_mode": "none", "ground_stiffness": [soft.stiffness]}
    sim["ground_damping"] = soft.damping
    res = run_closed_loop(tmp_path / "run", planner, sim, domain=domain_for_tests(60), timeout=400)
    assert res.exit_code == 0, _logs(res)
    (step,) = res.steps
    assert step.success and step.ground_stiffness == soft.stiffness
    assert step.planner.startswith("SUCCESS: robust_feedback plan"), step.planner
    h, v = _nondim_errors(res.steps)
    assert max(h.max(), v.max()) < 5e-3 + 1e-3, (h, v)

    contents = read_bag(res.bag)
    ((sp_stamp, sp),) = contents.setpoints
    ((td_stamp, td),) = contents.touchdowns
    ((policy_stamp, policy),) = contents.policies
    assert policy_stamp == sp_stamp == td_stamp  # one plan, one origin
    assert policy.sensed == "leg_length" and np.any(np.asarray(policy.stiffness_coefficients))
    # The recorded messages are the plan: with the policy they run the step
    # the simulator ran, without it (the feed-forward alone) they miss.
    start, goal = (1.1, 1.0), (1.1, 1.0)
    closed = convert.plan_from_messages(sp, td, UNITS, start, goal, policy=policy)
    open_loop = convert.plan_from_messages(sp, td, UNITS, start, goal)
    ran = simulate(closed, 0.0, ground=soft)
    assert ran.apex_height * UNITS.leg_length == pytest.approx(step.apex_height_m, abs=1e-6)
    assert apex_error(simulate(open_loop, 0.0, ground=soft)) > 5e-2


def test_a_robot_whose_answers_are_lost_runs_the_steps_prepared_after_them(tmp_path):
    """Every answer after the first is lost on the way (the simulator's
    answer_loss 1; the planner answers each request, the robot never sees
    one): at each apex the robot runs the step the planner published on
    prepared_step after the plan in force, from its true apex, over ground
    offsets of +-0.05 and a goal change published ahead. Without it the held
    set point falls within a step (bench/clocked_loop.py --sim answer_loss=1.0
    run_prepared=false)."""
    sim = {
        "clock": "clocked",
        "steps": 16,
        "bump_mode": "uniform",
        "bump_range": [-0.05, 0.05],
        "seed": 7,
        "goal_mode": "schedule",
        "goal_schedule": [6.0, 1.1, 0.9 * V, 10.0, 1.15, 1.1 * V],
        "answer_loss": 1.0,
        "publish_rate": 100.0,
    }
    res = run_closed_loop(
        tmp_path, {"time_budget": 0.0}, sim, domain=domain_for_tests(17), timeout=300
    )
    assert res.exit_code == 0, _logs(res)
    steps = res.steps
    assert len(steps) == 16 and all(s.success for s in steps), _logs(res)
    assert all(s.ran_prepared and s.source is None for s in steps[1:]), [
        (s.step, s.ran_prepared, s.source) for s in steps
    ]
    # Each ran from the apex the step before reached, which its prediction
    # matches (the robust cases reach the goal on any offset): its own goal met.
    h, v = _nondim_errors(steps)
    assert h.max() < 1e-3 and v.max() < 1e-3, (h.max(), v.max())
    # The bag holds each prepared step (the recorder's topics).
    assert read_bag(res.bag).topics.get("/prepared_step", 0) >= 15
    # The new goal, published ahead, was prepared and reached.
    last = steps[-1]
    assert last.apex_speed_mps == pytest.approx(1.1 * V, abs=1e-2), last
    assert last.apex_height_m == pytest.approx(1.15, abs=1e-2), last


def test_clocked_loop_with_preparation_is_never_late(tmp_path):
    """The robot's time runs on while the planner works (clock: clocked): with
    steps prepared a step ahead, every step's plan is in force before its
    touchdown over 60 steps (bench/clocked_loop.py runs longer ones), the
    prepared plans answer most apexes, and none of them jumps the set point
    beyond 1e-6 m without being flagged."""
    sim = {
        "clock": "clocked",
        "steps": 60,
        "bump_mode": "uniform",
        "bump_range": [-0.05, 0.05],
        "seed": 5,
        "goal_mode": "schedule",
        "goal_schedule": [24.0, 1.1, 0.8 * V, 18.0, 1.1, 1.2 * V, 18.0, 1.1, 1.0 * V],
        "publish_rate": 100.0,
    }
    res = run_closed_loop(
        tmp_path, {"time_budget": 0.0}, sim, domain=domain_for_tests(16), timeout=400
    )
    assert res.exit_code == 0, _logs(res)
    steps = res.steps
    assert len(steps) == 60 and all(s.success for s in steps)
    late = [s.step for s in steps if s.late]
    assert not late, (late, _logs(res))
    # The planner's own time on each call lies within the call's.
    for s in steps[1:]:
        assert 0.0 < s.planner_latency_s <= s.latency_s, s
    prepared = [s for s in steps if s.source == "prepared"]
    assert len(prepared) >= 36, [s.source for s in steps]  # 60 %, as over 100 steps
    # A prepared answer starts from the leg state the actuator holds at the
    # apex, at rest: in force before its set point moves, it takes over with
    # no jump; one that comes after that rest (0.1-0.15 sqrt(l0/g), about 48
    # ms: how many do depends on the machine's speed, so bench/clocked_loop.py
    # counts them, column moved) takes over flagged.
    for s in steps[1:]:
        if abs(s.setpoint_jump_m) > 1e-6:  # a jump comes with its flag
            assert s.source in ("replanned", "planned", "fallback") or not s.in_rest(), s
            # ... and is joined (join_handover), not switched at once, where
            # the flight before the new plan's earliest touchdown allows it.
            if s.plan_arrival_s < 0.5 * s.deadline_s:
                assert s.join_duration_s > 0.0, s
    h, v = _nondim_errors(steps)
    assert h.max() < 1e-3 and v.max() < 1e-3


def test_a_recorded_run_replays_and_a_change_is_caught(loops, tmp_path):
    """aslip replay: the recorded run's requests asked again of the core as
    the run was configured give its plans again (each was solved cold for its
    request) and exit 0; a changed case set moves the set points past a
    threshold and exits 1, with the table and plot written."""
    import json

    res = loops["robust"]

    def replay(*args):
        cmd = [sys.executable, "-m", "aslip_planner_ros.cli", "replay", str(res.bag), *args]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=600)

    same = replay("--out", str(tmp_path / "same"), "--max-setpoint-change", "1e-6")
    assert same.returncode == 0, same.stdout[-3000:] + same.stderr[-3000:]
    rows = json.loads((tmp_path / "same" / "replay.json").read_text())
    assert [r["step"] for r in rows] == list(range(20))
    assert all(r["code_before"] == r["code_now"] == "SUCCESS" for r in rows)
    assert max(r["setpoint_change_m"] for r in rows) < 1e-6
    assert max(r["apex_error_now"] for r in rows) < 1e-3
    # The same simulation of the same plans: the same apex errors.
    assert max(abs(r["apex_error_now"] - r["apex_error_before"]) for r in rows) < 1e-6
    changed = tmp_path / "changed.yaml"
    changed.write_text("/**:\n  ros__parameters:\n    ground_offsets: [0.08, 0.04, -0.04, -0.08]\n")
    moved = replay(
        "--params-file",
        str(changed),
        "--out",
        str(tmp_path / "moved"),
        "--max-setpoint-change",
        "1e-6",
    )
    assert moved.returncode == 1, moved.stdout[-3000:] + moved.stderr[-3000:]
    assert "PAST THRESHOLD: step 0: set point moved" in moved.stdout
    assert (tmp_path / "moved" / "replay.png").stat().st_size > 10_000
    assert "| step | ground [m] |" in (tmp_path / "moved" / "replay.md").read_text()
