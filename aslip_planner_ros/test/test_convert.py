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
