"""Planners, checked against the independent simulation."""

import math

import numpy as np
import pytest

from aslip_planner_ros.core import model as mdl
from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.plan import Plan
from aslip_planner_ros.core.simulate import default_offsets, simulate, simulate_many
from aslip_planner_ros.core.solve.solver import PlanningError, plan_step

TOL = 1e-3


def test_min_effort_plan_reaches_its_goal_in_simulation(min_effort_plan):
    assert min_effort_plan.solver.success
    res = simulate(min_effort_plan, 0.0)
    assert res.success, res.reason
    assert abs(res.apex_height_error) < TOL
    assert abs(res.apex_speed_error) < TOL


def test_robust_plan_reaches_goal_at_each_optimised_disturbance(robust_plan):
    for case in robust_plan.cases:
        res = simulate(robust_plan, case.offset)
        assert res.success, (case.offset, res.reason)
        assert abs(res.apex_height_error) < TOL, case.offset
        assert abs(res.apex_speed_error) < TOL, case.offset
        # The simulation reproduces the collocation's touchdown and lift-off.
        assert res.t_touchdown == pytest.approx(case.t_touchdown, abs=1e-3)
        assert res.t_liftoff == pytest.approx(case.t_liftoff, abs=1e-3)


@pytest.mark.parametrize("fixture", ["robust_plan", "robust_cubic_plan"])
def test_robust_beats_min_effort_over_eleven_disturbances(fixture, request, min_effort_plan):
    robust = request.getfixturevalue(fixture)
    rob = simulate_many(robust)
    me = simulate_many(min_effort_plan)
    assert len(rob) == 11 and [r.offset for r in rob] == default_offsets()
    assert all(r.success for r in rob), [(r.offset, r.reason) for r in rob]
    assert max(abs(r.apex_height_error) for r in rob) < TOL
    assert max(abs(r.apex_speed_error) for r in rob) < TOL
    both = [(m, r) for m, r in zip(me, rob) if m.success and abs(r.offset) > 1e-9]
    h_ratio = np.mean([abs(m.apex_height_error) for m, _ in both]) / np.mean(
        [abs(r.apex_height_error) for _, r in both]
    )
    v_ratio = np.mean([abs(m.apex_speed_error) for m, _ in both]) / np.mean(
        [abs(r.apex_speed_error) for _, r in both]
    )
    assert h_ratio > 43 and v_ratio > 81  # the paper's average ratios


def test_input_linking_holds_at_every_node(robust_plan):
    sp = robust_plan.setpoint
    # The published profile is the NLP's from before the first touchdown to the
    # apex hold (in flight outside that the set point moves only the leg).
    lo = min(c.t_touchdown for c in robust_plan.cases) - 0.05
    for case in robust_plan.cases:
        # The input is the shared profile itself; each node's set point is linked.
        t = np.asarray(case.time)
        inside = (t >= lo) & (t <= sp.hold_from)
        assert inside.sum() > len(t) / 2
        r0, dr0, _ = sp.evaluate(t[inside])
        assert np.max(np.abs(np.asarray(case.r0)[inside] - r0)) < 1e-7
        assert np.max(np.abs(np.asarray(case.dr0)[inside] - dr0)) < 1e-7
    assert robust_plan.solver.linking_residual < 1e-7


def test_plans_respect_limits_and_guards(robust_plan, min_effort_plan):
    p = mdl.ModelParams()
    for plan in (robust_plan, min_effort_plan):
        assert plan.solver.constraint_violation < 1e-8
        for case in plan.cases:
            assert p.r0_min - 1e-9 <= min(case.r0) and max(case.r0) <= p.r0_max + 1e-9
            assert max(abs(a) for a in case.accel) <= p.accel_max + 1e-9
            k = case.phase.index(1)
            y_td, r0_td = case.y[k], case.r0[k]
            assert y_td - r0_td * math.cos(case.theta) == pytest.approx(0.0, abs=1e-8)
            stance = [f for f, ph in zip(case.force, case.phase) if ph == 1]
            assert min(stance) > -1e-8 and abs(stance[-1]) < 1e-8
            assert case.vy[-1] == pytest.approx(0.0, abs=1e-8)
            assert case.y[-1] == pytest.approx(plan.goal[0], abs=1e-8)
            assert case.y[0] == pytest.approx(plan.start[0] - case.offset, abs=1e-8)


def test_periodic_leg_state(min_effort_plan, robust_plan):
    for plan in (min_effort_plan, robust_plan):
        nom = plan.nominal
        assert nom.r0[-1] == pytest.approx(nom.r0[0], abs=1e-8)
        assert nom.dr0[-1] == pytest.approx(nom.dr0[0], abs=1e-8)


def test_robust_touchdown_schedule_steepens_for_later_touchdowns(robust_plan):
    td = robust_plan.touchdown
    by_time = sorted(robust_plan.cases, key=lambda c: c.t_touchdown)
    # Later touchdown = lower ground (negative offset): the paper's leg retraction.
    assert [c.offset for c in by_time] == sorted((c.offset for c in by_time), reverse=True)
    assert td.times == sorted(td.times)


def test_plan_round_trips_through_json(tmp_path, robust_plan):
    path = tmp_path / "plan.json"
    robust_plan.save(path)
    loaded = Plan.load(path)
    assert loaded.to_dict() == robust_plan.to_dict()
    a, b = simulate(robust_plan, 0.03), simulate(loaded, 0.03)
    assert a.apex_height_error == b.apex_height_error


def test_fixed_foot_policy_of_min_effort_plan(min_effort_plan):
    nom = min_effort_plan.nominal
    k = nom.phase.index(1)
    foot_x = nom.x[k] + nom.r0[k] * math.sin(nom.theta)
    v = min_effort_plan.start[1]
    for off in (-0.1, 0.1):
        res = simulate(min_effort_plan, off)
        r0, _, _ = min_effort_plan.setpoint.evaluate(res.t_touchdown)
        x_foot = v * res.t_touchdown + r0 * math.sin(res.touchdown_angle)
        assert x_foot == pytest.approx(foot_x, abs=1e-4)


@pytest.mark.parametrize(
    "start, goal, word",
    [
        ((float("nan"), 1.0), (1.1, 1.0), "non-finite"),
        ((0.5, 1.0), (1.1, 1.0), "too low"),
        ((1.1, -0.5), (1.1, 1.0), "speed"),
        ((1.1, 1.0), (1.1, 50.0), "speed"),
        (("a", 1.0), (1.1, 1.0), "must be"),
    ],
)
def test_bad_requests_are_rejected_clearly(start, goal, word):
    with pytest.raises(PlanningError) as err:
        plan_step(PlannerConfig(method="min_effort"), start, goal)
    assert err.value.code == ("INVALID_GOAL" if start == (1.1, 1.0) else "INVALID_STATE")
    assert word in str(err.value)


def test_unknown_method_is_rejected():
    with pytest.raises(PlanningError) as err:
        plan_step(PlannerConfig(method="fastest"), (1.1, 1.0), (1.1, 1.0))
    assert err.value.code == "INVALID_PARAMETERS" and "fastest" in str(err.value)


def test_solver_failure_is_reported_with_its_status():
    cfg = PlannerConfig(method="min_effort", max_iter=2)
    with pytest.raises(PlanningError) as err:
        plan_step(cfg, (1.1, 1.0), (1.2, 1.1))
    assert err.value.code == "NOT_CONVERGED"
    assert err.value.stats.status == "Maximum_Iterations_Exceeded"
    assert "did not converge" in str(err.value)


def test_request_checks_import_without_casadi():
    import subprocess
    import sys

    code = (
        "import sys; from aslip_planner_ros.core.requests import check_apex, ErrorCode; "
        "check_apex('start', (1.1, 1.0)); assert 'casadi' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_cache_keys_follow_the_config_fields():
    base = PlannerConfig()
    # A field that changes the NLP changes the structure key ...
    assert base.with_(control_points=12).structure_key() != base.structure_key()
    assert base.with_(tail_brake=0.5).structure_key() != base.structure_key()
    # ... IPOPT options change only the solver key, the offsets neither.
    assert base.with_(tol=1e-6).structure_key() == base.structure_key()
    assert base.with_(tol=1e-6).solver_key() != base.solver_key()
    assert base.with_(disturbances=(0.2, 0.1, -0.1, -0.2)).solver_key() == base.solver_key()


@pytest.mark.parametrize("method", ["min_effort", "robust"])
def test_a_plan_from_a_given_leg_state_starts_there_and_holds(method):
    """The step starts from the actuator's leg state (continuity), and an
    independent simulation of its inputs still reaches the goal apex."""
    leg = (0.9, 0.1)
    plan = plan_step(PlannerConfig(method=method), (1.12, 1.0), (1.1, 1.0), leg=leg)
    assert plan.start_leg == "given"
    assert plan.setpoint.r0_start == pytest.approx(leg[0], abs=1e-8)
    assert plan.setpoint.dr0_start == pytest.approx(leg[1], abs=1e-8)
    nominal = simulate_many(plan, offsets=[0.0])[0]
    assert nominal.success
    assert abs(nominal.apex_height_error) < 1e-3 and abs(nominal.apex_speed_error) < 1e-3
    if method == "robust":
        results = simulate_many(plan)
        assert all(r.success for r in results)
        assert max(abs(r.apex_height_error) for r in results) < 1e-3


def test_a_leg_state_no_step_starts_from_resets_the_leg():
    # Fully extended and still extending: r0 leaves its range at once.
    plan = plan_step(PlannerConfig(method="min_effort"), (1.1, 1.0), (1.1, 1.0), leg=(1.0, 3.0))
    assert plan.start_leg == "reset" and plan.setpoint.r0_start < 1.0
    assert simulate_many(plan, offsets=[0.0])[0].success


@pytest.mark.parametrize("leg", [(math.nan, 0.0), (0.3, 0.0), (0.9, 10.0), (0.9,)])
def test_a_malformed_leg_state_is_invalid_state(leg):
    with pytest.raises(PlanningError) as err:
        plan_step(PlannerConfig(method="min_effort"), (1.1, 1.0), (1.1, 1.0), leg=leg)
    assert err.value.code == "INVALID_STATE"
