"""Policy plans (methods/robust_feedback.py, policy.py): a stance feedback on
the leg's own length and rate beside the shared profile, checked as every
plan is, by the independent simulation applying the law on the simulated
leg; with zero gains it is the open-loop plan."""

import dataclasses
import math

import numpy as np
import pytest

from aslip_planner_ros.core.cases import CaseSetOptions, CaseSpec, case_set
from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.model import Ground
from aslip_planner_ros.core.plan import Plan
from aslip_planner_ros.core.policy import FeedbackPolicy, bernstein
from aslip_planner_ros.core.requests import StepRequest
from aslip_planner_ros.core.simulate import apex_error, simulate, simulate_case
from aslip_planner_ros.core.solve.solver import plan_step, plan_step_raw
from aslip_planner_ros.core.sweep import offset_sweep

STEADY = ((1.1, 1.0), (1.1, 1.0))
BAND = 5e-3  # the policy plan's twin goal band (its default)
# What the simulation may add to a planned apex error: the collocation's own
# error (the height cases' simulated errors were 4e-5 to 7e-5, the soft case's
# 4e-5 over its planned error), with a margin.
COLLOCATION = 1e-3


def test_the_law_is_its_gains_polynomials_held_beyond_their_span():
    t = np.linspace(-0.5, 2.0, 101)
    # Bernstein coefficients all equal: that constant everywhere (a partition of unity).
    np.testing.assert_allclose(bernstein([3.0] * 5, t / 1.2), 3.0, rtol=0, atol=1e-12)
    ramp = FeedbackPolicy(1.0, [0.0, 10.0], [2.0, 2.0])
    k, d = ramp.gains(np.array([-1.0, 0.0, 0.25, 1.0, 3.0]))
    np.testing.assert_allclose(k, [0.0, 0.0, 2.5, 10.0, 10.0])
    np.testing.assert_allclose(d, 2.0)
    # r0'' = a_ff + K (r - r_td) + D r'
    assert ramp.accel(1.0, 0.25, 0.9, 1.0, -0.5) == pytest.approx(1.0 + 2.5 * -0.1 + 2.0 * -0.5)
    zero = FeedbackPolicy(1.2, [0.0] * 4, [0.0] * 4)
    assert zero.is_zero and zero.accel(0.7, 0.3, 0.8, 1.0, -1.0) == 0.7
    assert FeedbackPolicy.from_dict(ramp.to_dict()) == ramp
    for bad, match in (
        (FeedbackPolicy(1.0, [1.0], [1.0, 2.0]), "as many"),
        (FeedbackPolicy(1.0, [math.nan], [1.0]), "finite"),
        (FeedbackPolicy(0.0, [1.0], [1.0]), "positive"),
        (FeedbackPolicy(1.0, [1.0], [1.0], sensed="force"), "unknown sensed"),
    ):
        with pytest.raises(ValueError, match=match):
            bad.check()


@pytest.fixture(scope="module")
def open_loop_plan():
    return plan_step(PlannerConfig(), *STEADY)


def test_a_zero_policy_simulates_as_the_open_loop_plan(open_loop_plan):
    """The simulation's closed loop (the set point integrated with the body
    from the policy) with zero gains is the open-loop step, on rigid and
    soft ground and from a wrong start apex. (The two integrations take
    their own steps, with two states more in the closed loop: at rtol 1e-10
    they agree to 1e-8 at events and dense samples, not bit for bit.)"""
    plan = open_loop_plan
    zero = dataclasses.replace(plan, policy=FeedbackPolicy(1.2, [0.0] * 4, [0.0] * 4))
    for kwargs in (
        {"offset": 0.07},
        {"offset": -0.1},
        {"ground": Ground(40.0, 0.89)},
        {"start_error": (0.0, 0.02)},
    ):
        a, b = simulate(plan, **kwargs), simulate(zero, **kwargs)
        assert a.success and b.success
        for name in ("apex_height", "apex_speed", "t_touchdown", "t_liftoff", "peak_leg_force"):
            assert getattr(b, name) == pytest.approx(getattr(a, name), abs=1e-7), name


def test_with_only_ground_height_cases_the_policy_plan_is_the_open_loop_plan(open_loop_plan):
    """The open-loop plan meets every condition of the policy NLP with zero
    gains (its cases touch down apart), and the solve ends where it starts."""
    plan = plan_step(PlannerConfig(method="robust_feedback"), *STEADY)
    assert plan.method == "robust_feedback" and plan.policy is not None
    assert plan.policy.is_zero
    t = np.linspace(0.0, plan.nominal.duration, 200)
    np.testing.assert_allclose(
        plan.setpoint.evaluate(t)[0], open_loop_plan.setpoint.evaluate(t)[0], atol=1e-9
    )


@pytest.fixture(scope="module")
def soft_cases():
    model = PlannerConfig().model
    return case_set("height+impedance", model, CaseSetOptions(ground_stiffness_ratios=(2.0,)))


@pytest.fixture(scope="module")
def policy_solution(soft_cases):
    cfg = PlannerConfig(method="robust_feedback", disturbances=soft_cases, max_wall_time=120.0)
    return (cfg, *plan_step_raw(cfg, *STEADY))


@pytest.fixture(scope="module")
def policy_plan(policy_solution):
    return policy_solution[1]


def _soft(plan) -> CaseSpec:
    (spec,) = [tr.case for tr in plan.cases if tr.case.compliant]
    return spec


def test_a_policy_plan_meets_soft_ground_that_the_open_loop_plan_cannot(policy_plan, soft_cases):
    """Soft ground at twice the leg's stiffness under the nominal touchdown:
    the open-loop plan's one time-indexed set point leaves it far from the
    goal; the policy plan meets it within its band, as the independent
    simulation of the law on that ground shows, and keeps every height case,
    every offset between them, the set point's range and its acceleration
    limit."""
    plan = policy_plan
    assert plan.policy is not None and not plan.policy.is_zero
    soft = _soft(plan)
    planned = {tr.case: max(map(abs, e)) for tr, e in zip(plan.cases, plan.goal_errors())}
    assert planned[soft] <= BAND + 1e-9
    for tr in plan.cases:
        res = simulate_case(plan, tr.case)
        assert res.success, (tr.case, res.reason)  # the leg's range held (simulate's leg_limit)
        assert res.peak_setpoint_accel <= plan_limit(plan)
        if tr.case.compliant:
            assert apex_error(res) <= BAND + COLLOCATION
            assert abs(apex_error(res) - planned[soft]) < COLLOCATION
        else:
            assert apex_error(res) < 1e-3
    sweep = offset_sweep(plan)
    assert len(sweep.offsets) >= 21 and sweep.largest < 1e-3

    open_loop = plan_step(PlannerConfig(disturbances=soft_cases, max_wall_time=120.0), *STEADY)
    assert apex_error(simulate_case(open_loop, _soft(open_loop))) > 0.1


def plan_limit(plan) -> float:
    return plan.config["model"]["accel_max"] * (1.0 + 1e-6)


def test_a_policy_plan_file_keeps_its_law_and_older_files_are_open_loop(policy_plan, tmp_path):
    path = tmp_path / "policy.json"
    policy_plan.save(path)
    loaded = Plan.load(path)
    assert loaded.policy == policy_plan.policy
    soft = _soft(policy_plan)
    got, want = simulate_case(loaded, soft), simulate_case(policy_plan, soft)
    assert apex_error(got) == pytest.approx(apex_error(want), abs=1e-12)
    d = policy_plan.to_dict()
    assert d["format_version"] == 5
    d["format_version"] = 4
    del d["policy"]
    assert Plan.from_dict(d).policy is None  # written before policies: open loop
    d["format_version"], d["policy"] = 5, {"span": -1.0, "stiffness_gain": [1], "damping_gain": [1]}
    with pytest.raises(ValueError, match="span must be positive"):
        Plan.from_dict(d)


@pytest.mark.ros  # the node's parameters and request decoding (message classes)
def test_the_node_serves_policy_plans_and_a_gait_library_does_not_store_them():
    """The planner node publishes a policy plan's feedback (setpoint_policy,
    test_closed_loop), so the method is a parameter and a request's method
    like any other; a gait library stores set points alone, so it keeps no
    policy method."""
    from types import SimpleNamespace

    from aslip_planner_ros.core.methods import method_names, stored_method_names
    from aslip_planner_ros.core.solve.library import METHODS
    from aslip_planner_ros.node.params import PLANNER_PARAMETERS, settings_from
    from aslip_planner_ros.node.planner.decode import settings_for

    values = {name: default for name, (default, _) in PLANNER_PARAMETERS.items()}
    settings = settings_from({**values, "method": "robust_feedback"})
    assert settings.config.method == "robust_feedback"
    request = SimpleNamespace(method="robust_feedback", fallback="")
    asked = settings_for(request, settings_from(values))
    assert asked.config.method == "robust_feedback"
    assert "robust_feedback" in method_names() and "robust_feedback" not in stored_method_names()
    assert METHODS == stored_method_names()


def test_a_solution_its_law_does_not_reproduce_is_refused(policy_solution):
    """The method simulates every case of its plan before it answers: a
    solution whose gains do not produce its cases' motion (here the solved
    one with its gains tripled) is marked failed, with the gap."""
    from aslip_planner_ros.core.methods.robust_feedback import verify

    cfg, _, raw = policy_solution
    request = StepRequest(*STEADY)
    good = dataclasses.replace(raw, stats=dataclasses.replace(raw.stats))
    verify(cfg, good, request)
    assert good.stats.success
    x = raw.x.copy()
    for name in ("fb_stiffness", "fb_damping"):
        raw.problem.pack(x, name, 3.0 * raw.problem.unpack(raw.x, name))
    bad = dataclasses.replace(raw, x=x, stats=dataclasses.replace(raw.stats))
    verify(cfg, bad, request)
    assert not bad.stats.success and bad.stats.status.startswith("Simulation_Disagrees")


def test_where_no_policy_is_found_the_answer_is_the_open_loop_robust_plan(soft_cases, monkeypatch):
    """A feedback solve that stops short (here one band, capped at one
    iteration) leaves the request with the open-loop robust plan of the same
    cases, which the method solved first as its seed: robust over the height
    cases, no policy, its method named; with open_loop_stand_in false the
    policy's failure is the answer."""
    from aslip_planner_ros.core.methods import robust_feedback
    from aslip_planner_ros.core.requests import PlanningError

    monkeypatch.setattr(robust_feedback, "BAND_CAP", 1)
    monkeypatch.setattr(robust_feedback, "BAND_STEPS", (1.0,))  # one NLP to build
    cfg = PlannerConfig(method="robust_feedback", disturbances=soft_cases, max_wall_time=120.0)
    plan = plan_step(cfg, *STEADY)
    assert plan.method == "robust" and plan.policy is None and plan.robust
    assert "_Without_Policy_" in plan.solver.status
    for tr in plan.cases:
        res = simulate_case(plan, tr.case)
        assert res.success, (tr.case, res.reason)
        if not tr.case.compliant:
            assert apex_error(res) < 1e-3
    assert offset_sweep(plan).largest < 1e-3
    with pytest.raises(PlanningError) as err:
        plan_step(cfg.with_(open_loop_stand_in=False), *STEADY)
    assert err.value.code == "NOT_CONVERGED"
