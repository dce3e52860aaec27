"""Messages <-> core plans, without a running ROS graph."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytestmark = pytest.mark.ros  # needs ROS 2: pytest -m "not ros" runs the core alone

pytest.importorskip("trajectory_msgs")

from aslip_planner_ros.core.config import PlannerConfig  # noqa: E402
from aslip_planner_ros.core.model import Units  # noqa: E402
from aslip_planner_ros.core.plan import Plan, SetpointProfile, TouchdownSchedule  # noqa: E402
from aslip_planner_ros.core.simulate import simulate  # noqa: E402
from aslip_planner_ros.node import convert  # noqa: E402

UNITS = Units(leg_length=0.9, mass=30.0, gravity=9.81)


def _ns(msg):
    return [p.time_from_start.sec * 10**9 + p.time_from_start.nanosec for p in msg.points]


@pytest.mark.parametrize("fixture", ["robust_plan", "min_effort_plan", "robust_cubic_plan"])
def test_plan_survives_the_messages(fixture, request):
    plan = request.getfixturevalue(fixture)
    sp = convert.setpoint_message(plan, UNITS, 42)
    td = convert.touchdown_message(plan, UNITS, 42)
    assert np.all(np.diff(_ns(sp)) > 0) and np.all(np.diff(_ns(td)) > 0)
    back = convert.plan_from_messages(sp, td, UNITS, plan.start, plan.goal)
    for off in (-0.07, 0.0, 0.04):
        a, b = simulate(plan, off), simulate(back, off)
        assert a.reason == b.reason
        linking = PlannerConfig.from_dict(plan.config).linking
        tol = 1e-6 if linking == "linear" else 1e-4
        assert b.apex_height_error == pytest.approx(a.apex_height_error, abs=tol)


def test_breaks_next_to_grid_samples_keep_times_increasing():
    # A break a hair after a grid sample must not give two equal stamps.
    breaks = [0.0, 0.5 + 1e-10, 1.0 + 3e-7, 1.4]
    coeffs = [[1.0, -2.0, 0.5], [0.0, 0.5, -0.5]]
    plan = Plan(
        "test",
        (1.1, 1.0),
        (1.1, 1.0),
        SetpointProfile(breaks, coeffs, 0.9, 0.0),
        TouchdownSchedule([0.0], [0.3]),
    )
    plan.cases = []
    t = convert.setpoint_times(plan)
    assert set(breaks) <= set(t)
    assert np.all(np.diff(_ns(convert.setpoint_message(plan, UNITS, 0))) > 0)


def test_malformed_trajectories_are_rejected():
    from trajectory_msgs.msg import JointTrajectory

    bad = JointTrajectory(joint_names=["elbow"])
    with pytest.raises(convert.MessageError):
        convert.plan_from_messages(bad, bad, UNITS, (1.1, 1.0), (1.1, 1.0))


def test_config_file_gives_every_parameter_its_declared_default():
    from pathlib import Path

    import yaml

    from aslip_planner_ros.node.params import PLANNER_PARAMETERS

    path = Path(__file__).parents[1] / "config" / "planner.yaml"
    nested = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]
    params = {}  # as ROS names them: a nested key is group.name
    for key, value in nested.items():
        if isinstance(value, dict):
            params.update({f"{key}.{name}": v for name, v in value.items()})
        else:
            params[key] = value
    assert params.keys() == PLANNER_PARAMETERS.keys()
    for name, (default, _descriptor) in PLANNER_PARAMETERS.items():
        assert params[name] == pytest.approx(default), name


def test_statistics_carry_the_gait_figures_and_the_step_goal_in_si(robust_plan):
    import dataclasses
    import math

    plan = dataclasses.replace(robust_plan, steps_to_goal=3, goal=(1.15, 1.2))
    msg = convert.statistics_msg(plan, 0.2, None, units=UNITS)
    w = plan.gait["worst"]
    assert msg.peak_leg_force == pytest.approx(w["peak_leg_force"] * 30.0 * 9.81)
    assert msg.min_leg_length == pytest.approx(w["min_leg_length"] * 0.9)
    assert msg.max_compression == pytest.approx(w["max_compression"] * 0.9)
    assert msg.steps_to_goal == 3 and msg.step_goal_height == pytest.approx(1.15 * 0.9)
    assert msg.step_goal_speed == pytest.approx(1.2 * math.sqrt(9.81 * 0.9))
    none = convert.statistics_msg(None, 0.2, None, {"status": "Infeasible"}, UNITS)
    assert none.steps_to_goal == 0 and math.isnan(none.peak_leg_force)


def test_apex_frames_are_map_odom_or_none_unless_set_otherwise():
    from aslip_planner_ros.core.requests import ErrorCode
    from aslip_planner_ros.node.params import PLANNER_PARAMETERS, settings_from

    msg = convert.apex_msg(1.1, 1.0, UNITS, 1, frame="odom")
    convert.check_header("start", msg, stamped=True)  # REP 105's odom by default
    msg.header.frame_id = "base_link"
    with pytest.raises(convert.HeaderError) as err:
        convert.check_header("start", msg, stamped=True)
    assert err.value.code == ErrorCode.INVALID_FRAME and "'map', 'odom', ''" in str(err.value)
    msg.header.frame_id = "odom"
    with pytest.raises(convert.HeaderError):
        convert.check_header("start", msg, stamped=True, frames=("map",))
    values = {name: default for name, (default, _) in PLANNER_PARAMETERS.items()}
    assert settings_from(values).apex_frames == ("map", "odom", "")
    assert settings_from({**values, "apex_frames": ["map"]}).apex_frames == ("map",)
    with pytest.raises(ValueError, match="at least one frame"):
        settings_from({**values, "apex_frames": []})


def test_a_start_stamped_ahead_of_the_node_s_clock_half_a_leg_state_and_a_huge_budget():
    """Inputs that used to be planned with a wrong meaning (a time origin
    years ahead, a leg state dropped unsaid) or answered INTERNAL (a budget of
    1e308 s overflowed a timer) get their codes."""
    from aslip_planner_ros.core.requests import ErrorCode
    from aslip_planner_ros.node.params import PLANNER_PARAMETERS, settings_from

    now = 1_800_000_000 * 10**9
    ahead = int((convert.STAMP_AHEAD_S + 0.5) * 1e9)
    for stamp, ok in ((now - 10**9, True), (now + ahead - 10**9, True), (now + ahead, False)):
        msg = convert.apex_msg(1.1, 1.0, UNITS, stamp)
        if ok:
            convert.check_header("start", msg, stamped=True, now_ns=now)
        else:
            with pytest.raises(convert.HeaderError, match="ahead of the node's clock") as err:
                convert.check_header("start", msg, stamped=True, now_ns=now)
            assert err.value.code == ErrorCode.INVALID_STAMP
    years = convert.apex_msg(1.1, 1.0, UNITS, now + 7 * 365 * 86400 * 10**9)
    convert.check_header("start", years, stamped=True, now_ns=0)  # sim time before /clock
    convert.check_header("goal", years, stamped=False, now_ns=now)  # a goal has no time
    msg = convert.apex_msg(1.1, 1.0, UNITS, now, leg=(0.9, 0.0))
    assert convert.leg_from_msg(msg, UNITS) == pytest.approx((0.9, 0.0))
    msg.leg_setpoint_rate = math.nan
    with pytest.raises(convert.MessageError, match="half a leg state"):
        convert.leg_from_msg(msg, UNITS)
    msg.leg_setpoint = math.nan
    assert convert.leg_from_msg(msg, UNITS) is None
    settings = settings_from({name: default for name, (default, _) in PLANNER_PARAMETERS.items()})
    for budget in (1e308, math.inf, math.nan):
        with pytest.raises(ValueError, match="time_budget must be finite and at most"):
            settings.budget_s(1.1, budget)
    assert settings.budget_s(1.1, 2.5) == 2.5 and settings.budget_s(1.1, -1.0) is None


def test_joint_names_and_the_rep103_angle_are_parameters(robust_plan):
    names = convert.TrajectoryNames("knee_length", "hip_pitch", "rep103")
    sp = convert.setpoint_message(robust_plan, UNITS, 0, names)
    td = convert.touchdown_message(robust_plan, UNITS, 0, names)
    assert sp.joint_names == ["knee_length"] and td.joint_names == ["hip_pitch"]
    ahead = convert.touchdown_message(robust_plan, UNITS, 0)  # the default: foot ahead
    assert ahead.joint_names == [convert.TOUCHDOWN_JOINT]
    angles = [p.positions[0] for p in td.points]
    assert angles == pytest.approx([-p.positions[0] for p in ahead.points])
    assert max(p.positions[0] for p in ahead.points) > 0.1  # foot ahead at touchdown
    back = convert.plan_from_messages(
        sp, td, UNITS, robust_plan.start, robust_plan.goal, None, names
    )
    t = np.linspace(*robust_plan.touchdown.times[:: len(robust_plan.touchdown.times) - 1], 7)
    assert back.touchdown.angle(t) == pytest.approx(robust_plan.touchdown.angle(t), abs=1e-6)
    with pytest.raises(convert.MessageError, match="knee_length"):  # read with the default names
        convert.plan_from_messages(sp, td, UNITS, robust_plan.start, robust_plan.goal)
    for bad in (("a", "a", "rep103"), ("", "b", "rep103"), ("a", "b", "clockwise")):
        with pytest.raises(ValueError):
            convert.TrajectoryNames(*bad).validate()


def test_gait_limit_parameters_are_si_and_the_old_names_refused():
    from aslip_planner_ros.node.params import PLANNER_PARAMETERS, settings_from

    values = {name: default for name, (default, _) in PLANNER_PARAMETERS.items()}
    robot = {"leg_length": 0.9, "mass": 30.0, "gravity": 9.81}
    si = {"gait_limits.max_leg_force": 1500.0, "gait_limits.min_leg_length": 0.63}
    si |= {"gait_limits.max_compression": 0.18, "gait_limits.apex_leg_length": 0.81}
    limits = settings_from({**values, **robot, **si}).config.limits
    assert limits.max_leg_force == pytest.approx(1500.0 / (30.0 * 9.81))
    assert limits.min_leg_length == pytest.approx(0.7)
    assert limits.max_compression == pytest.approx(0.2)
    assert limits.apex_leg_length == pytest.approx(0.9)
    assert "max_leg_force" not in PLANNER_PARAMETERS
    with pytest.raises(ValueError, match=r"min_leg_length \[l0\] was replaced by gait_limits"):
        settings_from({**values, "min_leg_length": 0.7})


def test_the_readme_parameter_table_is_the_node_s():
    """Every parameter in the README's table, each once, with when it may be
    set as the node has it (live, unconfigured, read-only)."""
    import re
    from pathlib import Path

    from aslip_planner_ros.node.params import LIVE_PARAMETERS, PLANNER_PARAMETERS

    text = (Path(__file__).parents[2] / "README.md").read_text()
    table = text.split("## Parameters", 1)[1].split("\n## ", 1)[0]
    rows = [line.split("|")[1:-1] for line in table.splitlines() if line.startswith("| `")]
    when = {}
    for cells in rows:
        for name in re.findall(r"`([^`]+)`", cells[0]):
            assert name not in when, name
            when[name] = cells[2].strip()
    assert when.keys() == PLANNER_PARAMETERS.keys()
    for name, (_, descriptor) in PLANNER_PARAMETERS.items():
        live = name in LIVE_PARAMETERS
        expect = "live" if live else "read-only" if descriptor.read_only else "unconfigured"
        assert when[name] == expect, name


def _bernstein_held(coefficients, s: float) -> float:
    """The test's own Bernstein polynomial, held at its ends outside [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    n = len(coefficients) - 1
    return sum(c * math.comb(n, i) * s**i * (1 - s) ** (n - i) for i, c in enumerate(coefficients))


def _policy_step_in_si(plan, msg, ground_m: float) -> tuple:
    """One step in SI of plan's feed-forward and touchdown angle with the
    stance law applied as SetpointPolicy's comment states it, from the
    message's SI coefficients alone: (apex height above the stance ground
    [m], apex speed [m/s])."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    from aslip_planner_ros.core.model import ModelParams

    model = ModelParams(**plan.config["model"])
    T, g, m = UNITS.time, UNITS.gravity, UNITS.mass
    k, b = UNITS.stiffness_si(model.stiffness), UNITS.damping_si(model.damping)

    def feedforward(t):
        r, v, a = plan.setpoint.evaluate(t / T)
        return UNITS.to_si(float(r), "length"), UNITS.to_si(float(v), "speed"), g * float(a)

    h0, v0 = UNITS.to_si(plan.start[0], "length"), UNITS.to_si(plan.start[1], "speed")

    def gap(t):
        return (
            h0
            - ground_m
            - 0.5 * g * t * t
            - feedforward(t)[0] * math.cos(float(plan.touchdown.angle(t / T)))
        )

    grid = np.linspace(1e-4, 2.0 * math.sqrt(2 * h0 / g), 4000)
    i = next(j for j, t in enumerate(grid) if gap(t) <= 0)
    t_td = brentq(gap, grid[i - 1], grid[i], xtol=1e-13)
    r0_td, dr0_td, _ = feedforward(t_td)
    theta = float(plan.touchdown.angle(t_td / T))
    s0 = [-r0_td * math.sin(theta), h0 - ground_m - 0.5 * g * t_td**2, v0, -g * t_td]
    r_td = math.hypot(s0[0], s0[1])

    def stance(t, s):
        x, y, vx, vy, r0, dr0 = s
        r = math.hypot(x, y)
        rate = (x * vx + y * vy) / r
        force = k * (r0 - r) + b * (dr0 - rate)
        tau = (t - t_td) / msg.span
        gain_k = _bernstein_held(msg.stiffness_coefficients, tau)
        gain_d = _bernstein_held(msg.damping_coefficients, tau)
        acc = feedforward(t)[2] + gain_k * (r - r_td) + gain_d * rate  # the message's law
        return [vx, vy, force / m * x / r, force / m * y / r - g, dr0, acc]

    def liftoff(t, s):
        x, y, vx, vy, r0, dr0 = s
        r = math.hypot(x, y)
        return k * (r0 - r) + b * (dr0 - (x * vx + y * vy) / r)

    liftoff.terminal, liftoff.direction = True, -1
    sol = solve_ivp(
        stance, (t_td, t_td + 2.0), [*s0, r0_td, dr0_td], events=liftoff, rtol=1e-11, atol=1e-12
    )
    assert sol.status == 1, "no lift-off"
    _, y, vx, vy, _, _ = sol.y_events[0][0]
    return y + vy * vy / (2 * g), vx


def test_a_policy_message_carries_the_law_a_controller_applies_in_si(robust_plan):
    """SetpointPolicy in SI: a controller that applies the law of its comment
    from the message's coefficients and its own leg sensing runs the step
    the core simulates for the plan's policy (its samples are the same
    polynomials), and the message read back is the plan's policy; an
    open-loop plan's message is empty and reads back as none."""
    import dataclasses

    from aslip_planner_ros.core.policy import FeedbackPolicy

    policy = FeedbackPolicy(1.2, [4.0, -6.0, 3.0, 1.0], [1.5, -1.0, 0.5, 0.0])
    plan = dataclasses.replace(robust_plan, policy=policy)
    msg = convert.policy_message(plan, UNITS, 42)
    assert msg.sensed == "leg_length" and msg.span == pytest.approx(1.2 * UNITS.time)
    for tau, k, d in zip(msg.gain_times, msg.stiffness_gain, msg.damping_gain):
        assert k == pytest.approx(_bernstein_held(msg.stiffness_coefficients, tau / msg.span))
        assert d == pytest.approx(_bernstein_held(msg.damping_coefficients, tau / msg.span))
    # K [g / l0] -> [1 / s^2], D [1 / sqrt(l0 / g)] -> [1 / s]
    assert msg.stiffness_coefficients[0] == pytest.approx(4.0 * 9.81 / 0.9)
    assert msg.damping_coefficients[0] == pytest.approx(1.5 / UNITS.time)
    t, r = np.asarray(msg.nominal_times), np.asarray(msg.nominal_leg_length)
    nominal = plan.nominal
    assert t[0] == pytest.approx(UNITS.to_si(nominal.t_touchdown, "time"))
    assert r[0] == pytest.approx(UNITS.to_si(nominal.r0[nominal.phase.index(1)], "length"))
    assert r.min() < r[0] and len(t) == nominal.phase.count(1)

    sp = convert.setpoint_message(plan, UNITS, 42)
    td = convert.touchdown_message(plan, UNITS, 42)
    back = convert.plan_from_messages(sp, td, UNITS, plan.start, plan.goal, policy=msg)
    assert back.policy.stiffness_gain == pytest.approx(policy.stiffness_gain, rel=1e-12)
    assert back.policy.damping_gain == pytest.approx(policy.damping_gain, rel=1e-12)
    assert back.policy.span == pytest.approx(policy.span, rel=1e-12)
    for offset in (0.0, 0.05):
        core, open_loop = simulate(plan, offset), simulate(robust_plan, offset)
        height, speed = _policy_step_in_si(plan, msg, UNITS.to_si(offset, "length"))
        assert height == pytest.approx(UNITS.to_si(core.apex_height, "length"), abs=1e-6)
        assert speed == pytest.approx(UNITS.to_si(core.apex_speed, "speed"), abs=1e-6)
        # ... and the law is what moved it from the open-loop step.
        assert abs(core.apex_height - open_loop.apex_height) > 1e-3
    empty = convert.policy_message(robust_plan, UNITS, 42)
    assert not empty.sensed and not list(empty.stiffness_coefficients)
    assert convert.policy_from_message(empty, UNITS) is None


def test_a_malformed_policy_message_is_refused():
    from aslip_planner_interfaces.msg import SetpointPolicy

    good = dict(sensed="leg_length", span=0.4, stiffness_coefficients=[1.0, 2.0])
    for change, match in (
        ({"damping_coefficients": [1.0]}, "as many"),
        ({"damping_coefficients": [1.0, math.nan]}, "finite"),
        ({"damping_coefficients": [1.0, 2.0], "span": 0.0}, "positive"),
        ({"damping_coefficients": [1.0, 2.0], "sensed": "leg_force"}, "unknown sensed"),
    ):
        msg = SetpointPolicy(**{**good, **change})
        with pytest.raises(convert.MessageError, match=match):
            convert.policy_from_message(msg, UNITS)


def test_the_example_controller_applies_the_policy_from_its_leg_sensing(robust_plan):
    """examples/leg_controller.py's StanceFeedback: the message's gains are
    the plan's (in SI), nothing is added before contact, and over a stance
    it integrates the law from the sensed length and rate as an ODE solver
    does (its semi-implicit Euler at 2 kHz: within 1 % of the offset)."""
    import dataclasses

    from scipy.integrate import solve_ivp

    from aslip_planner_ros.core.policy import FeedbackPolicy

    from .ros_harness import load_example

    example = load_example("leg_controller")
    policy = FeedbackPolicy(1.2, [4.0, -6.0, 3.0, 1.0], [1.5, -1.0, 0.5, 0.0])
    msg = convert.policy_message(dataclasses.replace(robust_plan, policy=policy), UNITS, 42)
    feedback = example.StanceFeedback.of(msg)
    assert example.StanceFeedback.of(convert.policy_message(robust_plan, UNITS, 42)) is None
    k_si, d_si = 9.81 / 0.9, 1.0 / UNITS.time
    for tau in np.linspace(0.0, 0.6, 13):
        k, d = policy.gains(UNITS.from_si(tau, "time"))
        assert feedback.gains(tau) == pytest.approx((k * k_si, d * d_si), rel=1e-12)

    r_td, depth, stance = 0.7, 0.06, 0.3  # [m], [m], [s]: a compression and back

    def sensed(t):
        w = math.pi / stance
        return r_td - depth * math.sin(w * t), -depth * w * math.cos(w * t)

    dt = 5e-4
    assert feedback.step(0.0, False, sensed(0.0)) == (0.0, 0.0)  # in flight: nothing
    assert feedback.step(0.01, False, sensed(0.0)) == (0.0, 0.0)
    t0 = 0.01
    for t in np.arange(t0 + dt, t0 + stance + dt / 2, dt):
        offset, rate = feedback.step(t, True, sensed(t - t0))

    def law(t, s):
        k, d = feedback.gains(t)
        r, v = sensed(t)
        return [s[1], k * (r - r_td) + d * v]

    ref = solve_ivp(law, (0.0, stance), [0.0, 0.0], rtol=1e-10, atol=1e-12).y[:, -1]
    scale = max(abs(ref[0]), 1e-3)
    assert abs(ref[0]) > 1e-3  # the feedback moved the set point
    assert abs(offset - ref[0]) < 0.01 * scale and abs(rate - ref[1]) < 0.01 * abs(ref[1]) + 1e-3
