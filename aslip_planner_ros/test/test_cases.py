"""Disturbance cases as data: soft ground and start-speed errors in the robust NLP.

Every plan is checked by the independent testing simulation: a case the plan
says it meets exactly must be met there, and a case it meets as closely as the
input allows must show there the goal error the plan predicts.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from aslip_planner_ros.core.cases import NOMINAL, CaseSetOptions, CaseSpec, case_set
from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.model import ModelParams
from aslip_planner_ros.core.nlp import ipopt
from aslip_planner_ros.core.nlp.problem import violation
from aslip_planner_ros.core.nlp.readout import extract_plan
from aslip_planner_ros.core.plan import Plan, PlanFileError, SolverStats
from aslip_planner_ros.core.simulate import simulate
from aslip_planner_ros.core.solve.library import GaitLibrary
from aslip_planner_ros.core.solve.solver import plan_step, plan_step_raw

START, GOAL = (1.1, 1.0), (1.15, 1.1)
LEG = (0.9, 0.0)
SOFT = (CaseSpec(0.0, 40.0, 0.89), CaseSpec(0.0, 200.0, 0.89))
REFERENCE = Path(__file__).parent / "data" / "height_plan_reference.json"


def _err(r) -> float:
    assert r.success, r.reason
    return max(abs(r.apex_height_error), abs(r.apex_speed_error))


@pytest.fixture(scope="module")
def height_plan():
    return plan_step(PlannerConfig(), START, GOAL, leg=LEG)


@pytest.fixture(scope="module")
def combined_plan():
    cfg = PlannerConfig(disturbances=case_set("height+impedance", ModelParams()))
    return plan_step(cfg, START, GOAL, leg=LEG)


def test_case_sets_and_specs():
    m = ModelParams()
    assert case_set("height", m) == PlannerConfig().disturbances
    soft = case_set("height+impedance", m)
    assert [c.ground_stiffness for c in soft if c.compliant] == [40.0, 200.0]
    every = case_set("all", m, CaseSetOptions(speed_errors=(0.01,)))
    assert every[-1] == CaseSpec(speed_error=0.01)
    cfg = PlannerConfig(disturbances=(0.1, NOMINAL, 0.1, {"offset": -0.1}))
    assert cfg.cases == (NOMINAL, CaseSpec(0.1), CaseSpec(-0.1))  # nominal first, once each
    assert PlannerConfig(method="min_effort", disturbances=soft).cases == (NOMINAL,)
    # Warm starts try the quick L-BFGS attempt only where no case shares a touchdown.
    assert PlannerConfig().quick_warm_used
    assert not PlannerConfig(disturbances=soft).quick_warm_used
    assert not PlannerConfig(quasi_newton_warm_iter=0).quick_warm_used
    spec = SOFT[0]
    assert json.loads(json.dumps(spec.to_dict()))["ground_stiffness"] == 40.0
    assert CaseSpec.from_dict(NOMINAL.to_dict()) == NOMINAL  # rigid: null and back to inf
    with pytest.raises(ValueError, match="case set"):
        case_set("mud", m)
    with pytest.raises(ValueError, match="ratio"):
        case_set("height+impedance", m, CaseSetOptions(ground_stiffness_ratios=(-1.0,)))
    for bad in (CaseSpec(speed_error=math.nan), CaseSpec(0.0, 0.0, 1.0), CaseSpec(0.6)):
        with pytest.raises(ValueError):
            PlannerConfig(disturbances=(bad,)).validate()


def test_configs_written_with_offsets_still_read():
    old = PlannerConfig().to_dict()
    old.pop("disturbances")
    old["offsets"] = [0.1, -0.1]
    assert PlannerConfig.from_dict(old).cases == (NOMINAL, CaseSpec(0.1), CaseSpec(-0.1))


def test_height_cases_plan_as_before():
    """The rigid, height-only plan seeded case by case (the seed of before) is
    the one planned before cases were specs. Held without asking how IPOPT
    gets there, which depends on the machine's floating point (the same solve
    takes 80 iterations with OpenBLAS's SkylakeX kernels, 139 with Haswell's,
    77 with Prescott's): the reference's decision vector solves today's NLP,
    reads out to the reference's set point and touchdown schedule, and a
    fresh solve reaches the same plan as far as the robot can tell."""
    ref = json.loads(REFERENCE.read_text())
    start, goal = tuple(ref["start"]), tuple(ref["goal"])
    # IPOPT's own convergence test, as then (a feasibility stop ends earlier).
    before = PlannerConfig(robust_seed="cases", stop_when_feasible=False)
    # The holds change the published profile in flight only (readout.apex_hold,
    # start_hold); without them it is the reference's.
    bare = before.with_(apex_leg_hold=False, start_hold=0.0)
    problem = ipopt.problem_for(before)
    assert ipopt.problem_for(bare) is problem  # the holds are no part of the NLP
    x, params = np.asarray(ref["x"]), np.asarray(ref["params"])
    nlp, bnd = problem.nlp, problem.bounds
    g = np.asarray(ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])(x, params)).ravel()
    # Every constraint and bound of today's NLP holds at the reference point
    # within the tolerance its solve met (only function evaluations here:
    # roundings of 1e-14, on any machine).
    assert violation(x, g, bnd["lbx"], bnd["ubx"], bnd["lbg"], bnd["ubg"]) <= before.tol
    stats = SolverStats(True, "Solve_Succeeded", ref["iterations"], 0.0, 0.0, 0.0)
    raw = ipopt.RawSolution(problem, x, params, stats, np.zeros_like(x), np.zeros_like(g))
    plan = extract_plan(bare, raw, start, goal)
    np.testing.assert_allclose(plan.setpoint.breaks, ref["breaks"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(plan.setpoint.accel_coeffs, ref["coeffs"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(plan.touchdown.angles, ref["angles"], rtol=0, atol=1e-9)
    held = extract_plan(before, raw, start, goal)
    np.testing.assert_allclose(held.touchdown.angles, ref["angles"], rtol=0, atol=1e-9)
    first_touchdown = min(c.t_touchdown for c in held.cases)
    t = np.linspace(first_touchdown, held.setpoint.hold_from - 1e-9, 200)
    np.testing.assert_allclose(held.setpoint.evaluate(t), plan.setpoint.evaluate(t), atol=1e-9)
    # A fresh solve, by whatever path this machine's arithmetic takes. The
    # robust NLP has no cost: its solutions form a set, and paths of three
    # BLAS kernels ended 1.1e-4 l0 apart in the set point and 1.1e-5 rad in
    # the touchdown angles, with simulated apexes equal to 3e-8. The same
    # plan for a robot: set points within 1e-3 l0 (a millimetre on a 1 m
    # leg), angles within 1e-4 rad, and the independent simulation's apex
    # outcomes within 1e-5 of the reference's at optimised and in-between
    # offsets (a hundredth of the 1e-3 the plan is held to).
    fresh = plan_step(bare, start, goal)
    assert fresh.solver.success and fresh.solver.constraint_violation <= before.tol
    t = np.linspace(0.0, min(plan.setpoint.breaks[-1], fresh.setpoint.breaks[-1]), 400)
    r0 = np.asarray(fresh.setpoint.evaluate(t))[0] - np.asarray(plan.setpoint.evaluate(t))[0]
    assert np.max(np.abs(r0)) < 1e-3
    np.testing.assert_allclose(fresh.touchdown.angles, ref["angles"], rtol=0, atol=1e-4)
    np.testing.assert_allclose(fresh.touchdown.times, plan.touchdown.times, rtol=0, atol=1e-4)
    for offset in (-0.1, -0.075, -0.05, 0.0, 0.025, 0.05, 0.1):
        a, b = simulate(plan, offset), simulate(fresh, offset)
        assert a.success and b.success
        assert _err(a) < 1e-3
        assert abs(a.apex_height_error - b.apex_height_error) < 1e-5
        assert abs(a.apex_speed_error - b.apex_speed_error) < 1e-5


def test_one_soft_ground_case_and_the_simulation_agree():
    """A soft-ground case shares the nominal case's touchdown, so the plan meets
    its goal as closely as the input allows; the independent simulation on
    that ground shows the goal error the plan predicts."""
    cfg = PlannerConfig(disturbances=(SOFT[1],))
    plan = plan_step(cfg, START, GOAL, leg=LEG)
    (h0, v0), (h1, v1) = plan.goal_errors()
    assert max(abs(h0), abs(v0)) < 1e-6
    soft = plan.cases[1]
    assert soft.case == SOFT[1] and max(soft.deflection) > 0.01  # the ground gave way
    r = simulate(plan, 0.0, ground=SOFT[1].ground)
    assert abs(r.apex_height_error - h1) < 2e-3 and abs(r.apex_speed_error - v1) < 2e-3
    assert _err(simulate(plan, 0.0)) < 1e-3


def test_combined_plan_keeps_the_height_cases_and_beats_height_only_on_soft_ground(
    height_plan, combined_plan
):
    plan = combined_plan
    for d in (-0.1, -0.05, 0.05, 0.1):  # optimised
        assert _err(simulate(plan, d)) < 1e-3
    for d in (-0.075, -0.025, 0.025, 0.075):  # between them
        assert _err(simulate(plan, d)) < 1e-2
    # The soft cases share the nominal case's touchdown: one angle, one point.
    thetas = [c.theta for c in plan.cases]
    assert thetas[5] == pytest.approx(thetas[0], abs=1e-9) == thetas[6]
    assert len(plan.touchdown.times) == 5
    errors = plan.goal_errors()
    for i, spec in ((5, SOFT[0]), (6, SOFT[1])):
        r = simulate(plan, 0.0, ground=spec.ground)
        # The independent simulation reproduces the goal error the plan predicts ...
        assert abs(r.apex_height_error - errors[i][0]) < 2e-3
        assert abs(r.apex_speed_error - errors[i][1]) < 2e-3
        # ... which is smaller than the height-only plan's on that ground.
        assert _err(r) < 0.8 * _err(simulate(height_plan, 0.0, ground=spec.ground))


def test_start_speed_error_cases(height_plan):
    dv = 0.02
    cfg = PlannerConfig(
        disturbances=case_set(
            "all",
            ModelParams(),
            CaseSetOptions(ground_stiffness_ratios=(10.0,), speed_errors=(dv, -dv)),
        )
    )
    plan = plan_step(cfg, START, GOAL, leg=LEG)
    errors = plan.goal_errors()
    for i, e in ((-2, dv), (-1, -dv)):
        assert plan.cases[i].case.speed_error == e
        r = simulate(plan, 0.0, start_error=(0.0, e))
        assert abs(r.apex_height_error - errors[i][0]) < 2e-3
        assert abs(r.apex_speed_error - errors[i][1]) < 2e-3
        assert _err(r) < 0.8 * _err(simulate(height_plan, 0.0, start_error=(0.0, e)))
    for d in (-0.1, 0.1):
        assert _err(simulate(plan, d)) < 1e-3


def test_plan_file_records_cases(combined_plan, tmp_path):
    path = tmp_path / "plan.json"
    combined_plan.save(path)
    d = json.loads(path.read_text())
    assert d["format_version"] == 5 and d["policy"] is None  # open loop
    assert d["cases"][5]["spec"]["ground_stiffness"] == 40.0
    assert d["cases"][0]["spec"]["ground_stiffness"] is None
    back = Plan.load(path)
    assert [c.case for c in back.cases] == [c.case for c in combined_plan.cases]
    assert (
        PlannerConfig.from_dict(back.config).cases
        == PlannerConfig.from_dict(combined_plan.config).cases
    )
    # A version 2 file: cases had an offset alone, rigid ground.
    for c in d["cases"]:
        c.pop("spec"), c.pop("deflection")
    d["format_version"] = 2
    old = Plan.from_dict(d)
    assert old.cases[5].case == CaseSpec(0.0) and not any(old.cases[5].deflection)
    d["format_version"] = 6
    with pytest.raises(PlanFileError, match="format_version"):
        Plan.from_dict(d)


class _SolveCounter(ipopt.Monitor):
    def __init__(self):
        self.seen = set()

    def due(self) -> bool:
        return True

    def on_iteration(self, solve, iteration, objective, violation):
        self.seen.add(solve)


def test_a_library_warm_starts_the_combined_case_set():
    cfg = PlannerConfig(disturbances=(0.1, -0.1, SOFT[1]))
    plan, raw = plan_step_raw(cfg, START, GOAL)
    lib = GaitLibrary.empty(cfg)
    lib.add("robust", (*START, *GOAL), raw, plan)
    assert lib.serves(cfg) and not lib.serves(PlannerConfig(disturbances=(0.1, -0.1)))
    with ipopt.monitored(_SolveCounter()) as solves:
        warm = plan_step(cfg, (1.11, 1.01), (1.14, 1.09), library=lib)
    # One IPOPT solve: the exact-Hessian warm start, no L-BFGS attempt first.
    assert warm.solver.warm_start and warm.solver.hessian == "exact"
    assert solves.seen == {1}
    assert _err(simulate(warm, 0.1)) < 1e-3
    r = simulate(warm, 0.0, ground=SOFT[1].ground)
    assert abs(r.apex_speed_error - warm.goal_errors()[3][1]) < 2e-3


def test_a_long_height_chain_is_seeded_from_every_other_case():
    """With thinned_seed_above 5, nine height cases solve cold from the plan
    of five of them (nominal, +-0.05, +-0.1: every other case of the chain and
    its ends), each case between interpolated in drop: a seed whose largest
    constraint violation is under a fifth of the nominal step's (that one
    breaks the start conditions by the offsets), on the same NLP; five
    cases, or thinned_seed_above 0 (the default), keep the nominal seed."""

    from aslip_planner_ros.core.config import CASE_GOAL_TOLERANCE
    from aslip_planner_ros.core.methods.robust import (
        THINNED_SEED_ABOVE,
        robust_seed,
        thinned_chain,
        thinned_seed,
    )
    from aslip_planner_ros.core.nlp import ipopt
    from aslip_planner_ros.core.nlp.problem import violation
    from aslip_planner_ros.core.sweep import offset_sweep

    nine = PlannerConfig(disturbances=(-0.1, -0.075, -0.05, -0.025, 0.025, 0.05, 0.075, 0.1))
    assert thinned_chain(nine) == ()  # off by default
    cfg = nine.with_(thinned_seed_above=THINNED_SEED_ABOVE)
    kept = thinned_chain(cfg)
    assert sorted(cfg.cases[i].touchdown_key()[0] for i in kept) == [-0.1, -0.05, 0.0, 0.05, 0.1]
    assert thinned_chain(PlannerConfig(thinned_seed_above=THINNED_SEED_ABOVE)) == ()
    assert cfg.structure_key() == nine.structure_key()
    start, goal = (1.2, 0.8), (1.25, 1.2)
    problem = ipopt.problem_for(cfg)
    g = ca.Function("g", [problem.nlp["x"], problem.nlp["p"]], [problem.nlp["g"]])
    b = problem.bounds

    def worst(seed):
        x, params = seed
        gx = np.asarray(g(x, params)).ravel()
        return violation(x, gx, b["lbx"], b["ubx"], b["lbg"], b["ubg"])

    thinned, nominal = worst(thinned_seed(cfg, start, goal)), worst(robust_seed(cfg, start, goal))
    assert thinned < 0.2 * nominal, (thinned, nominal)
    # The plan solved from it meets the band, and so does an independent
    # simulation at 21 offsets over the range (within 1e-3 between the cases).
    plan = plan_step(cfg, start, goal)
    errors = [(c.y[-1] - goal[0], c.vx[-1] - goal[1]) for c in plan.cases]
    assert max(map(abs, errors[0])) < 1e-8
    assert all(max(map(abs, e)) <= CASE_GOAL_TOLERANCE + 1e-9 for e in errors[1:])
    sweep = offset_sweep(plan)
    assert sweep.falls == 0 and sweep.largest < 1e-3, sweep.record()


def test_nine_height_cases_meet_their_band_and_the_simulation_agrees():
    """A 9-case plan (cold, a pair of the wide sample): each disturbance case
    ends within CASE_GOAL_TOLERANCE of the goal apex in the plan, the nominal
    case exactly, and an independent simulation of the plan's input at the
    11 design offsets (the optimised ones among them) reaches the next apex
    every time, within the band there plus the transcription's error, and
    within 1e-3 everywhere."""
    from aslip_planner_ros.core.config import CASE_GOAL_TOLERANCE
    from aslip_planner_ros.core.simulate import default_offsets, simulate_many

    offsets = (-0.1, -0.075, -0.05, -0.025, 0.025, 0.05, 0.075, 0.1)
    cfg = PlannerConfig(disturbances=offsets)
    start, goal = (1.253, 0.921), (1.108, 1.452)  # exactly: 6 s of attempts, here 18 iterations
    plan = plan_step(cfg, start, goal)
    assert plan.solver.success
    errors = [(c.y[-1] - goal[0], c.vx[-1] - goal[1]) for c in plan.cases]
    assert max(map(abs, errors[0])) < 1e-8
    assert all(max(map(abs, e)) <= CASE_GOAL_TOLERANCE + 1e-9 for e in errors[1:])
    sims = simulate_many(plan, sorted({*default_offsets(), *offsets}))
    assert all(r.success for r in sims), [r.reason for r in sims]
    worst = {r.offset: max(abs(r.apex_height_error), abs(r.apex_speed_error)) for r in sims}
    assert max(worst.values()) < 1e-3, worst
    assert all(worst[d] < CASE_GOAL_TOLERANCE + 5e-5 for d in offsets), worst
