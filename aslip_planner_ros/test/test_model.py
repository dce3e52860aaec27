"""Physics invariants of the model and the testing simulation."""

import math

import numpy as np
import pytest

from aslip_planner_ros.core import model as mdl
from aslip_planner_ros.core.plan import Plan, SetpointProfile, TouchdownSchedule
from aslip_planner_ros.core.simulate import simulate


def passive_plan(height=1.1, speed=1.0, r0=0.95, theta=0.3):
    """A plan with a still set point and a fixed touchdown angle."""
    return Plan(
        method="passive",
        start=(height, speed),
        goal=(height, speed),
        setpoint=SetpointProfile([0.0, 10.0], [[0.0]], r0, 0.0),
        touchdown=TouchdownSchedule([0.0], [theta]),
    )


def test_undamped_unactuated_bounce_conserves_energy():
    params = mdl.ModelParams(damping=1e-12)
    plan = passive_plan()
    res = simulate(plan, 0.0, params)
    assert res.success, res.reason
    tr = res.trace
    stance = tr["phase"] == 1
    foot_x = tr["x"][stance][0] - (-plan.setpoint.r0_start * math.sin(res.touchdown_angle))
    r = np.hypot(tr["x"] - foot_x, tr["y"])
    spring = np.where(stance, 0.5 * params.stiffness * (tr["r0"] - r) ** 2, 0.0)
    e = 0.5 * (tr["vx"] ** 2 + tr["vy"] ** 2) + tr["y"] + spring
    e0 = plan.start[0] + 0.5 * plan.start[1] ** 2
    assert np.max(np.abs(e - e0)) < 1e-8
    # At the apex all energy is back in height and forward speed.
    assert res.apex_height + 0.5 * res.apex_speed**2 == pytest.approx(e0, abs=1e-9)


def test_damping_dissipates_energy():
    res = simulate(passive_plan(), 0.0, mdl.ModelParams())
    e0 = 1.1 + 0.5
    assert res.success
    assert res.apex_height + 0.5 * res.apex_speed**2 < e0 - 1e-3


def test_guards_vanish_at_the_transitions():
    params = mdl.ModelParams()
    plan = passive_plan()
    res = simulate(plan, 0.0, params)
    tr = res.trace
    stance = np.flatnonzero(tr["phase"] == 1)
    first, last = stance[0], stance[-1]
    foot_x = tr["x"][first] + plan.setpoint.r0_start * math.sin(res.touchdown_angle)
    # Touchdown: the foot, at the scheduled angle, is on the ground.
    g_td = mdl.touchdown_guard(tr["y"][first], tr["r0"][first], 0.0, math.cos(res.touchdown_angle))
    assert abs(g_td) < 1e-9
    # Lift-off: zero leg force (not zero spring deflection).
    x, y, vx, vy = (tr[k][last] for k in ("x", "y", "vx", "vy"))
    f = mdl.leg_force(params, x - foot_x, y, vx, vy, tr["r0"][last], 0.0)
    assert abs(f) < 1e-8
    assert abs(mdl.leg_length(x - foot_x, y) - tr["r0"][last]) > 1e-4
    # Forces are non-negative during stance.
    assert np.all(tr["force"][stance] > -1e-9)


def test_ground_offset_shifts_touchdown_time():
    plan = passive_plan()
    up = simulate(plan, 0.05)
    down = simulate(plan, -0.05)
    assert up.t_touchdown < simulate(plan, 0.0).t_touchdown < down.t_touchdown
    # In descending flight the body falls freely: t = sqrt(2 (H - offset - r0 cos theta)).
    expect = math.sqrt(2 * (1.1 - 0.05 - 0.95 * math.cos(0.3)))
    assert up.t_touchdown == pytest.approx(expect, abs=1e-9)


def test_failures_are_detected_with_a_reason():
    # A near-vertical leg planted far too late: the body reaches the ground.
    assert simulate(passive_plan(theta=1.4, r0=0.5), 0.0).reason in (
        "fell_in_flight",
        "fell_in_stance",
    )
    assert simulate(passive_plan(height=0.9), 0.0).reason == "foot_below_ground"


def test_unit_conversion_round_trip():
    u = mdl.Units(leg_length=0.9, mass=30.0, gravity=9.81)
    assert u.time == pytest.approx(math.sqrt(0.9 / 9.81))
    for kind in ("length", "time", "speed", "accel", "force"):
        assert u.from_si(u.to_si(1.7, kind), kind) == pytest.approx(1.7)
    assert u.stiffness_si(20.0) == pytest.approx(20.0 * 30 * 9.81 / 0.9)
    with pytest.raises(ValueError):
        mdl.Units(leg_length=float("nan")).validate()
