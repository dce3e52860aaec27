"""A robot described in SI (core/robot.py, config/robot_*.yaml): its plans
checked in SI by a simulation written here, in SI, independent of the core's;
the scaling law; the actuator's rate limit held everywhere the set point is
published; the robot's apex range."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.model import ModelParams
from aslip_planner_ros.core.options import config_from
from aslip_planner_ros.core.requests import PlanningError
from aslip_planner_ros.core.robot import RobotDescription
from aslip_planner_ros.core.solve.solver import plan_step

CONFIG = Path(__file__).resolve().parents[1] / "config"
# A robot of its own: not the paper's nondimensional leg.
COMPACT = RobotDescription(
    leg_length=0.9,
    mass=12.0,
    gravity=9.81,
    stiffness=3000.0,
    damping=30.0,
    setpoint_range=(0.45, 0.9),
    setpoint_rate_limit=2.0,
    setpoint_accel_limit=40.0,
    apex_height_range=(0.7, 1.5),
    apex_speed_range=(0.0, 4.5),
)


def _robot_file(name: str) -> RobotDescription:
    group = yaml.safe_load((CONFIG / f"robot_{name}.yaml").read_text())["/**"]["ros__parameters"]
    r = group["robot"]
    return RobotDescription(
        r["leg_length"],
        r["mass"],
        r["gravity"],
        r["stiffness"],
        r["damping"],
        tuple(r["setpoint_range"]),
        r["setpoint_rate_limit"],
        r["setpoint_accel_limit"],
        tuple(r["apex_height_range"]),
        tuple(r["apex_speed_range"]),
    )


def _plan_si(robot: RobotDescription, start_si, goal_si, **options):
    """The plan of an SI request for robot (as the node makes it: the
    robot's options into config_from, the apexes into leg units)."""
    u = robot.units
    config = config_from({**robot.options(), **options})
    start = (u.from_si(start_si[0], "length"), u.from_si(start_si[1], "speed"))
    goal = (u.from_si(goal_si[0], "length"), u.from_si(goal_si[1], "speed"))
    return plan_step(config, start, goal), config


def _step_in_si(plan, robot: RobotDescription, start_si, ground_si=0.0):
    """One step in SI of the plan's set point and touchdown angle, with the
    robot's spring [N/m], damper [N s/m], mass [kg] and gravity: flight from
    the start apex to touchdown (body height = leg length x cos(angle), the
    spring at rest), stance about the fixed foot until the leg force is zero,
    flight to the apex. (apex height above the ground [m], apex speed [m/s],
    set-point samples [m, m/s] of the step) on ground ground_si higher."""
    u = robot.units
    T, l0, g, m = u.time, u.leg_length, u.gravity, u.mass
    k, b = robot.stiffness, robot.damping

    def r0(t):
        r, v, _ = plan.setpoint.evaluate(t / T)
        return l0 * float(r), u.speed * float(v)

    def angle(t):
        return float(plan.touchdown.angle(t / T))

    h0, v0 = start_si
    gap = lambda t: (h0 - ground_si - 0.5 * g * t * t) - r0(t)[0] * math.cos(angle(t))  # noqa: E731
    grid = np.linspace(1e-4, 2.0 * math.sqrt(2 * h0 / g), 4000)
    signs = [gap(t) for t in grid]
    i = next(j for j in range(len(grid)) if signs[j] <= 0)
    t_td = brentq(gap, grid[i - 1], grid[i], xtol=1e-13)
    x_td, y_td = v0 * t_td, h0 - ground_si - 0.5 * g * t_td**2
    foot = x_td + r0(t_td)[0] * math.sin(angle(t_td))

    def stance(t, s):
        x, y, vx, vy = s
        r = math.hypot(x, y)
        rr, rv = r0(t)
        force = k * (rr - r) + b * (rv - (x * vx + y * vy) / r)
        return [vx, vy, force / m * x / r, force / m * y / r - g]

    def liftoff(t, s):
        x, y, vx, vy = s
        r = math.hypot(x, y)
        rr, rv = r0(t)
        return k * (rr - r) + b * (rv - (x * vx + y * vy) / r)

    liftoff.terminal, liftoff.direction = True, -1
    s0 = [x_td - foot, y_td, v0, -g * t_td]
    sol = solve_ivp(stance, (t_td + 1e-9, t_td + 2.0), s0, events=liftoff, rtol=1e-11, atol=1e-12)
    assert sol.status == 1, "no lift-off"
    _, y, vx, vy = sol.y_events[0][0]
    return y + vy * vy / (2 * g), vx


def test_a_robot_of_its_own_reaches_its_goal_in_si():
    """The compact robot (0.9 m, 12 kg, 3000 N/m: its own nondimensional leg)
    planned from SI apexes: a step simulated here in SI from its set point
    and touchdown schedule reaches the goal apex on every ground height the
    plan was made for, within 1e-3 l0 and 1e-3 sqrt(g l0) (the project's
    aim), and its set point keeps the robot's limits in SI."""
    start, goal = (0.99, 2.8), (1.03, 3.2)
    plan, config = _plan_si(COMPACT, start, goal)
    u = COMPACT.units
    assert config.model.stiffness == pytest.approx(3000.0 * 0.9 / (12.0 * 9.81))
    for ground in (0.0, 0.045, -0.09):  # [m]: 0, +0.05 l0, -0.1 l0 (cases of the plan)
        height, speed = _step_in_si(plan, COMPACT, start, ground)
        assert abs(height - goal[0]) < 1e-3 * u.leg_length, (ground, height)
        assert abs(speed - goal[1]) < 1e-3 * u.speed, (ground, speed)
    t = np.linspace(0.0, plan.setpoint.t_end + 1.0, 20001)
    r, v, a = plan.setpoint.evaluate(t)
    assert u.to_si(r, "length").min() >= 0.45 - 1e-9 and u.to_si(r, "length").max() <= 0.9 + 1e-9
    assert np.abs(u.to_si(v, "speed")).max() <= 2.0 + 1e-9
    assert np.abs(u.to_si(a, "accel")).max() <= 40.0 + 1e-9


def test_the_same_nondimensional_robot_has_the_same_plan_scaled():
    """A robot whose nondimensional leg is the paper's (0.9 m, 12 kg, its
    spring and damper scaled) has the paper's plan for the same
    nondimensional apexes: the same set point in leg units, and in SI its
    times scaled by sqrt(l0 / g), lengths by l0, forces by m g."""
    u = COMPACT.units
    scaled = RobotDescription(
        leg_length=0.9,
        mass=12.0,
        gravity=9.81,
        stiffness=20.0 * u.force / u.leg_length,
        damping=0.89 * u.mass * math.sqrt(u.gravity / u.leg_length),
        setpoint_accel_limit=5.0 * u.gravity,
    )
    start_si = (1.1 * u.leg_length, 1.0 * u.speed)
    goal_si = (1.15 * u.leg_length, 1.2 * u.speed)
    plan, config = _plan_si(scaled, start_si, goal_si)
    paper = plan_step(PlannerConfig(), (1.1, 1.0), (1.15, 1.2))
    for name in ("stiffness", "damping", "accel_max"):
        assert getattr(config.model, name) == pytest.approx(getattr(ModelParams(), name), 1e-12)
    t = np.linspace(0.0, paper.nominal.duration, 400)
    assert np.abs(plan.setpoint.evaluate(t)[0] - paper.setpoint.evaluate(t)[0]).max() < 1e-7
    duration_si = u.to_si(plan.nominal.duration, "time")
    assert duration_si == pytest.approx(paper.nominal.duration * math.sqrt(0.9 / 9.81), rel=1e-7)
    force_si = u.to_si(plan.gait["worst"]["peak_leg_force"], "force")
    assert force_si == pytest.approx(paper.gait["worst"]["peak_leg_force"] * 12.0 * 9.81, rel=1e-6)
    # ... and the simulation here, in SI, agrees with the goal in SI.
    height, speed = _step_in_si(plan, scaled, start_si)
    assert abs(height - goal_si[0]) < 1e-3 * 0.9 and abs(speed - goal_si[1]) < 1e-3 * u.speed


def test_a_rate_limit_that_binds_holds_in_the_published_set_point():
    """|r0'| of the paper's plan of a step reaches 0.61 sqrt(g l0); with a
    limit of 0.6 the robust plan keeps it on a dense sampling of the whole
    published set point (after the NLP's span too), and still reaches its
    goal in simulation."""
    from aslip_planner_ros.core.simulate import largest_apex_error

    def fastest(plan):
        t = np.linspace(0.0, plan.setpoint.t_end + 1.0, 40001)
        return float(np.abs(plan.setpoint.evaluate(t)[1]).max())

    free = plan_step(PlannerConfig(), (1.1, 1.0), (1.15, 1.2))
    assert fastest(free) > 0.6
    limited = plan_step(PlannerConfig(model=ModelParams(rate_max=0.6)), (1.1, 1.0), (1.15, 1.2))
    assert fastest(limited) <= 0.6
    assert largest_apex_error(limited) < 1e-3


def test_the_robots_apex_range_is_what_a_request_may_name():
    u = COMPACT.units
    config = config_from(COMPACT.options())
    leg = (0.99 / 0.9, 2.8 / u.speed)
    with pytest.raises(PlanningError) as err:
        plan_step(config, (1.6 / 0.9, leg[1]), leg)  # 1.6 m: above the robot's 1.5
    assert err.value.code == "INVALID_STATE" and "above" in str(err.value)
    with pytest.raises(PlanningError) as err:
        plan_step(config, leg, (leg[0], 4.6 / u.speed))  # faster than its 4.5 m/s
    assert err.value.code == "INVALID_GOAL"


def test_the_robot_files_describe_the_robots():
    """config/robot_paper.yaml is the paper's robot (the defaults, to the
    digits written); config/robot_compact.yaml the compact one above."""
    paper = _robot_file("paper")
    paper.validate()
    model, defaults = paper.model(), ModelParams()
    for name in ("stiffness", "damping", "r0_min", "r0_max", "accel_max", "rate_max"):
        assert getattr(model, name) == pytest.approx(getattr(defaults, name), rel=1e-6, abs=1e-12)
    limits = paper.request_limits()
    assert limits.height == pytest.approx((0.75, 2.0)) and limits.speed == pytest.approx((0, 3))
    assert _robot_file("compact") == COMPACT
    # Every value in SI, of a nondimensional model in units, back again.
    again = RobotDescription.of(COMPACT.units, COMPACT.model(), COMPACT.request_limits())
    for name in ("stiffness", "damping", "r0_min", "r0_max", "accel_max", "rate_max"):
        assert getattr(again.model(), name) == pytest.approx(getattr(COMPACT.model(), name))
    for name in ("stiffness", "damping", "setpoint_rate_limit", "setpoint_accel_limit"):
        assert getattr(again, name) == pytest.approx(getattr(COMPACT, name), rel=1e-12)


def test_a_robot_that_is_none_is_refused():
    with pytest.raises(ValueError, match="setpoint_range ends at 1 m, beyond leg_length 0.9"):
        RobotDescription(leg_length=0.9, setpoint_range=(0.4, 1.0)).validate()
    with pytest.raises(ValueError, match="stiffness"):
        RobotDescription(stiffness=-1.0).validate()
    with pytest.raises(ValueError, match="leg_length"):
        RobotDescription(leg_length=0.0).validate()
