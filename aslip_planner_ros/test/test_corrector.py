"""The Newton corrector of warm starts and the chord steps of a prepared step
(core/nlp/corrector.py): what they return as a solution meets every
constraint and bound, a limit they cannot hold is no solution, and the
planner falls back to IPOPT wherever they stop short."""

from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.nlp import ipopt
from aslip_planner_ros.core.nlp.corrector import NewtonCorrector
from aslip_planner_ros.core.nlp.ipopt import Deadline
from aslip_planner_ros.core.requests import StepRequest
from aslip_planner_ros.core.simulate import default_offsets, largest_apex_error, simulate_many
from aslip_planner_ros.core.solve.library import GaitLibrary
from aslip_planner_ros.core.solve.planner import Planner
from aslip_planner_ros.core.solve.recent import (
    ANCHORS,
    CHORD_NEAR,
    FACTORISED,
    KEPT_PER_LAYOUT,
    RecentSolutions,
)
from aslip_planner_ros.core.solve.solver import (
    CHORD_SOLVED,
    CONTINUATION,
    CONTINUATION_STEP,
    CONTINUATION_SUBSTEPS,
    CONTINUED,
    NEWTON,
    _continued,
    _warm_attempts,
    newton_used,
    plan_step,
    plan_step_raw,
    substeps,
)

STORED = ((1.1, 0.9), (1.15, 1.1))  # the stored solution's start and goal
REQUEST = ((1.12, 0.97), (1.13, 1.18))  # a request near it, off any grid


def _toy(with_row_limit: bool, pinned: bool = False):
    """x0 + x1 = p; x0 <= 0.4 as a constraint row or as a bound; pinned adds
    x0 - x1 = 0, so that x0 = p / 2 and the limit cannot be held for p > 0.8."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    rows = [x[0] + x[1] - p] + ([x[0] - x[1]] if pinned else [])
    lbg, ubg = [0.0] * len(rows), [0.0] * len(rows)
    ubx = [np.inf, np.inf]
    if with_row_limit:
        rows.append(x[0])
        lbg.append(-np.inf)
        ubg.append(0.4)
    else:
        ubx[0] = 0.4
    nlp = {"x": x, "p": p, "f": ca.SX(0), "g": ca.vertcat(*rows)}
    bounds = {"lbx": np.full(2, -np.inf), "ubx": np.array(ubx), "lbg": lbg, "ubg": ubg}
    return SimpleNamespace(nlp=nlp, bounds=bounds)


@pytest.mark.parametrize("with_row_limit", [True, False])
def test_a_limit_the_newton_step_breaks_is_held_at_that_limit(with_row_limit):
    corrector = NewtonCorrector(_toy(with_row_limit))
    # From (0.3, 0.7), solved for p = 1, to p = 2: the minimum-norm step goes
    # to (0.8, 1.2), past x0 <= 0.4; held there, x1 takes the rest.
    fix = corrector.correct(np.array([0.3, 0.7]), 2.0, tol=1e-9, max_steps=8)
    assert fix.success and fix.violation <= 1e-9
    assert fix.x[0] <= 0.4 + 1e-9 and abs(fix.x.sum() - 2.0) <= 1e-9
    assert fix.x == pytest.approx([0.4, 1.6], abs=1e-9)


def test_a_limit_that_cannot_be_held_is_no_solution():
    corrector = NewtonCorrector(_toy(True, pinned=True))
    fix = corrector.correct(np.array([0.3, 0.3]), 2.0, tol=1e-9, max_steps=8)
    assert not fix.success and fix.violation > 1e-3
    # Inside the limit the same NLP is corrected (x0 = x1 = p / 2).
    fix = corrector.correct(np.array([0.3, 0.3]), 0.7, tol=1e-9, max_steps=8)
    assert fix.success and fix.x == pytest.approx([0.35, 0.35], abs=1e-9)


def test_the_corrector_stops_when_asked():
    corrector = NewtonCorrector(_toy(True))
    fix = corrector.correct(np.array([0.3, 0.7]), 2.0, tol=1e-9, max_steps=8, stop=lambda: True)
    assert fix.steps == 0 and not fix.success


def _library_of_one(cfg):
    """A library holding one cold robust solution (STORED)."""
    plan, raw = plan_step_raw(cfg, *STORED)
    lib = GaitLibrary.empty(cfg)
    lib.add("robust", (*STORED[0], *STORED[1]), raw, plan)
    return lib, raw


def test_a_corrected_plan_meets_every_constraint_and_passes_the_simulation():
    """The corrected point is checked here again with the NLP's own constraint
    function (not the corrector's), and its plan by the independent forward
    simulation at 11 ground offsets, like every other plan."""
    cfg = PlannerConfig()
    assert newton_used(cfg)
    lib, _ = _library_of_one(cfg)
    plan, raw = plan_step_raw(cfg, *REQUEST, library=lib)
    s = plan.solver
    assert s.warm_start and s.hessian == "none" and s.status == ipopt.FEASIBLE_STOP
    assert 1 <= s.iterations <= 6 and s.constraint_violation <= cfg.tol
    nlp, bnd = raw.problem.nlp, raw.problem.bounds
    g = np.asarray(ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])(raw.x, raw.params)).ravel()
    assert np.all(g >= bnd["lbg"] - cfg.tol) and np.all(g <= bnd["ubg"] + cfg.tol)
    assert np.all(raw.x >= bnd["lbx"] - cfg.tol) and np.all(raw.x <= bnd["ubx"] + cfg.tol)
    assert plan.start == REQUEST[0] and plan.goal == REQUEST[1]
    results = simulate_many(plan)
    assert all(r.success for r in results)
    largest = max(max(abs(r.apex_height_error), abs(r.apex_speed_error)) for r in results)
    assert largest < 1e-3
    assert largest_apex_error(plan) == largest  # the benches' figure, the same simulation


def test_where_the_corrector_stops_short_ipopt_plans_the_request():
    cfg = PlannerConfig(newton_warm_steps=1)  # too few to converge from STORED
    lib, _ = _library_of_one(cfg)
    plan = plan_step(cfg, *REQUEST, library=lib)
    assert plan.solver.warm_start and plan.solver.hessian == "lbfgs"
    assert all(r.success for r in simulate_many(plan, [-0.1, 0.0, 0.1]))
    off = plan_step(cfg.with_(newton_warm_steps=0), *REQUEST, library=lib)
    assert off.solver.hessian == "lbfgs"  # 0: IPOPT alone


def test_only_nlps_without_cost_are_corrected_and_the_corrector_goes_first():
    cfg = PlannerConfig()
    assert newton_used(cfg) and not newton_used(cfg.with_(newton_warm_steps=0))
    assert not newton_used(cfg.with_(method="min_effort"))  # a cost: its optimum is wanted
    assert not newton_used(cfg.with_(robust_effort_weight=0.01))
    near = ["nearest", "next", "third"]
    order = _warm_attempts(cfg, near[:2], near)
    assert order[:3] == [(NEWTON, e) for e in near]
    assert order[3] == (CONTINUATION, None)  # from the nearest recent solution
    assert [m for m, _ in order[4:]] == [ipopt.WARM_LBFGS] * 2 + [ipopt.WARM] * 2
    no_newton = _warm_attempts(cfg.with_(newton_warm_steps=0), near[:2], near)
    assert all(m != CONTINUATION for m, _ in no_newton)  # the caller sends no near ones
    with pytest.raises(ValueError, match="newton_warm_steps"):
        PlannerConfig(newton_warm_steps=-1).validate()


def _nonlinear_toy():
    """x0^2 + x1 = p, x0 <= 0.9 as a bound: a curved constraint for chord steps."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    nlp = {"x": x, "p": p, "f": ca.SX(0), "g": x[0] ** 2 + x[1] - p}
    bounds = {"lbx": np.full(2, -np.inf), "ubx": np.array([0.9, np.inf]), "lbg": [0], "ubg": [0]}
    return SimpleNamespace(nlp=nlp, bounds=bounds)


def test_chord_steps_with_the_held_matrix_reach_a_nearby_solution():
    corrector = NewtonCorrector(_nonlinear_toy())
    x0 = np.array([0.5, 0.75])  # solves p = 1
    chord = corrector.factorise(x0, 1.0)
    fix = chord.correct(1.05, tol=1e-12)
    assert fix.success and fix.violation <= 1e-12
    assert fix.x[0] ** 2 + fix.x[1] == pytest.approx(1.05, abs=1e-12)
    assert fix.steps >= 2  # curved: the tangent step alone leaves a residual
    # The held matrix is that of x0: the same chord serves another request.
    again = chord.correct(0.97, tol=1e-12)
    assert again.success and again.x[0] ** 2 + again.x[1] == pytest.approx(0.97, abs=1e-12)
    assert np.array_equal(chord.x0, x0)


def test_chord_steps_hold_a_bound_they_break_and_fail_on_one_that_cannot_be_held():
    corrector = NewtonCorrector(_nonlinear_toy())
    chord = corrector.factorise(np.array([0.88, 0.2256]), 1.0)  # 0.88^2 + 0.2256 = 1
    # The minimum-norm steps to p = 1.1 push x0 past its bound of 0.9 (to
    # 0.92); held there (bordering the factorised matrix), x1 takes the rest.
    fix = chord.correct(1.1, tol=1e-12, max_steps=20)
    assert fix.success and fix.x == pytest.approx([0.9, 1.1 - 0.81], abs=1e-12)
    stopped = chord.correct(1.05, tol=1e-9, stop=lambda: True)
    assert stopped.steps == 0 and not stopped.success
    for with_row_limit in (True, False):  # x0 = x1 = p / 2 cannot hold x0 <= 0.4 at p = 2
        pinned = NewtonCorrector(_toy(with_row_limit, pinned=True))
        fix = pinned.factorise(np.array([0.3, 0.3]), 0.6).correct(2.0, tol=1e-9)
        assert not fix.success and fix.violation > 1e-3
        inside = pinned.factorise(np.array([0.3, 0.3]), 0.6).correct(0.7, tol=1e-12)
        assert inside.success and inside.x == pytest.approx([0.35, 0.35], abs=1e-12)


def test_a_request_near_a_factorised_step_is_solved_by_chord_steps():
    """A step kept factorised (as a prepared one is) answers a request near its
    start by chord steps; the point meets the NLP's own constraints and its
    plan passes the independent simulation at 21 ground offsets like a cold
    re-plan of the same request."""
    cfg = PlannerConfig()
    planner = Planner(cfg)
    plan, raw = planner.plan_raw(*STORED)
    planner.recent.remember(raw, plan.start, plan.goal)
    assert planner.factorise(raw, plan.start, plan.goal) > 0.0
    noisy = ((1.104, 0.907), STORED[1])  # estimate errors of 4 mm, 0.007
    got, graw = planner.plan_raw(*noisy, library=planner.recent)
    s = got.solver
    assert s.status == CHORD_SOLVED and s.warm_start and s.constraint_violation <= cfg.tol
    _meets_its_constraints(graw, cfg)
    assert got.start == noisy[0] and got.goal == noisy[1]
    offsets = default_offsets(21)
    chord_res = simulate_many(got, offsets)
    cold_res = simulate_many(plan_step(cfg, *noisy), offsets)
    assert all(r.success for r in chord_res + cold_res)
    worst = max(max(abs(r.apex_height_error), abs(r.apex_speed_error)) for r in chord_res)
    assert worst < 1e-3
    # Without chord steps the same request goes to the Newton corrector.
    off, _ = planner.plan_raw(*noisy, config=cfg.with_(chord_steps=0), library=planner.recent)
    assert off.solver.status == ipopt.FEASIBLE_STOP


def test_a_factorised_step_serves_only_near_requests_of_its_own_nlp():
    recent = RecentSolutions()
    cfg = PlannerConfig()
    problem = SimpleNamespace(config=cfg, param=lambda params, name: 1.0)
    raw = SimpleNamespace(problem=problem, params=None)
    recent.keep_factorised(raw, (1.1, 1.0), (1.1, 1.0), chord="kept")
    near = recent.factorised_for(cfg, (1.1 + CHORD_NEAR[0] * 0.9, 1.0), (1.1, 1.0))
    assert near is not None and near.chord == "kept"
    assert recent.factorised_for(cfg, (1.1 + CHORD_NEAR[0] * 1.1, 1.0), (1.1, 1.0)) is None
    assert recent.factorised_for(cfg, (1.1, 1.0), (1.1, 1.0 + CHORD_NEAR[1] * 1.1)) is None
    other = cfg.with_(fixed_start_leg=True)  # another NLP (the start leg's rows)
    assert recent.factorised_for(other, (1.1, 1.0), (1.1, 1.0)) is None
    for k in range(FACTORISED + 2):  # bounded: the latest kept, the nearest of them served
        recent.keep_factorised(raw, (1.1 - 0.001 * k, 1.0), (1.1, 1.0), chord=k)
    assert recent.factorised_for(cfg, (1.1, 1.0), (1.1, 1.0)).chord == 2  # 0 and 1 dropped
    with pytest.raises(ValueError, match="chord_steps"):
        PlannerConfig(chord_steps=-1).validate()


def _meets_its_constraints(raw, cfg) -> None:
    """raw's point meets the NLP's own constraints and bounds within tol
    (checked with the NLP's constraint function, not a corrector's)."""
    nlp, bnd = raw.problem.nlp, raw.problem.bounds
    g = np.asarray(ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])(raw.x, raw.params)).ravel()
    assert np.all(g >= bnd["lbg"] - cfg.tol) and np.all(g <= bnd["ubg"] + cfg.tol)
    assert np.all(raw.x >= bnd["lbx"] - cfg.tol) and np.all(raw.x <= bnd["ubx"] + cfg.tol)


def test_a_step_far_from_every_warm_start_is_reached_by_continuation():
    """The step into a new goal's region and that goal's hold step lie
    farther from the latest solution than a warm start reaches (recent.NEAR):
    the continuation from the nearest kept solution, in substeps of at most
    CONTINUATION_STEP, solves it from the leg state the node plans from; the
    point meets the NLP's own constraints and the plan passes the independent
    simulation at 21 ground offsets."""
    cfg = PlannerConfig()
    leg = (cfg.apex_hold_length, 0.0)
    planner = Planner(cfg)
    into = ((1.1, 0.8), (1.15, 1.3))  # a speed change of 0.5 sqrt(g l0)
    plan, raw = planner.plan_raw(*into, leg=leg)
    planner.recent.remember(raw, plan.start, plan.goal)
    hold = (into[1], into[1])
    latest = planner.recent.kept(raw.problem.config)[0]
    assert not planner.recent.is_near(latest, *hold)
    assert substeps(latest.key, *hold) == 2
    got, graw = planner.plan_raw(*hold, library=planner.recent, leg=leg)
    s = got.solver
    assert s.status == CONTINUED and s.warm_start and s.constraint_violation <= cfg.tol
    _meets_its_constraints(graw, cfg)
    assert got.start == hold[0] and got.goal == hold[1] and got.start_leg == "given"
    results = simulate_many(got, default_offsets(21))
    assert all(r.success for r in results)
    assert max(max(abs(r.apex_height_error), abs(r.apex_speed_error)) for r in results) < 1e-3


def test_with_nothing_recent_a_step_is_reached_by_continuation_from_the_anchors():
    """A solver process that has just warmed up holds no recent solution: the
    anchors (hold steps across the envelope, solved at warm-up from the leg
    state the node plans from) are where its first step starts. Its first
    step at start-up, a speed change of 0.6 sqrt(g l0) (a cold solve before),
    is reached by continuation; the point meets the NLP's own constraints and
    the plan passes the independent simulation at 21 ground offsets."""
    cfg = PlannerConfig()
    leg = (cfg.apex_hold_length, 0.0)
    planner = Planner(cfg)
    assert planner.anchor(cfg, leg) == len(ANCHORS)
    anchors = planner.recent.anchors(cfg)
    assert [e.key for e in anchors] == [(*a, *a) for a in ANCHORS]
    fresh = planner.recent.anchored()
    assert fresh.kept(cfg) == [] and fresh.serves(cfg)
    start, goal = (1.097, 0.612), (1.142, 1.211)
    got, graw = planner.plan_raw(start, goal, library=fresh, leg=leg)
    s = got.solver
    assert s.status == CONTINUED and s.warm_start and s.constraint_violation <= cfg.tol
    _meets_its_constraints(graw, cfg)
    assert got.start == start and got.goal == goal and got.start_leg == "given"
    results = simulate_many(got, default_offsets(21))
    assert all(r.success for r in results)
    assert max(max(abs(r.apex_height_error), abs(r.apex_speed_error)) for r in results) < 1e-3
    # Later solutions do not push the anchors out.
    for _ in range(KEPT_PER_LAYOUT + 1):
        fresh.remember(graw, start, goal)
    assert len(fresh.kept(cfg)) == KEPT_PER_LAYOUT
    assert [e.key for e in fresh.anchors(cfg)] == [e.key for e in anchors]
    # An NLP with a cost is not corrected by Newton steps: no anchors.
    assert Planner(cfg).anchor(cfg.with_(method="min_effort")) == 0


def test_a_continuation_is_tried_only_within_its_substeps_and_on_nlps_without_cost():
    cfg = PlannerConfig()
    key = (1.1, 1.0, 1.1, 1.0)
    assert substeps(key, (1.1, 1.0), (1.1, 1.0)) == 1
    assert substeps(key, (1.1, 1.0 + 2 * CONTINUATION_STEP[1]), (1.1, 1.0)) == 2
    assert substeps(key, (1.1, 1.0), (1.1 + 2.5 * CONTINUATION_STEP[0], 1.0)) == 3
    entry = SimpleNamespace(key=key, x=None, span=1.0)
    kept = SimpleNamespace(kept=lambda c: [entry], is_near=lambda e, s, g: False)
    too_far = (1.1, 1.0 + (CONTINUATION_SUBSTEPS + 0.5) * CONTINUATION_STEP[1])
    # Nothing is solved on the way to None (x None would fail a correction).
    at_key = StepRequest(key[:2], key[2:])
    assert _continued(cfg, StepRequest(too_far, (1.1, 1.0)), kept, Deadline()) is None
    assert _continued(cfg.with_(method="min_effort"), at_key, kept, Deadline()) is None
    assert _continued(cfg, at_key, SimpleNamespace(), Deadline()) is None
    recent = RecentSolutions()
    problem = SimpleNamespace(config=cfg, param=lambda params, name: 1.0)
    for k in range(KEPT_PER_LAYOUT + 2):  # bounded, latest first
        raw = SimpleNamespace(problem=problem, params=None, x=k, lam_x=None, lam_g=None)
        recent.remember(raw, (1.1, 1.0), (1.1, 1.0 + 0.01 * k))
    assert [e.x for e in recent.kept(cfg)] == list(range(KEPT_PER_LAYOUT + 1, 1, -1))


def test_the_warm_start_is_the_nearest_kept_solution_not_the_latest():
    """After a goal change the latest solution is the goal's hold step; a
    request from a noisy apex near the step prepared into the goal (kept one
    before it) warm-starts from that step. Nothing within recent.NEAR: none."""
    cfg = PlannerConfig()
    recent = RecentSolutions()
    problem = SimpleNamespace(config=cfg, param=lambda params, name: 1.0)
    into, hold = ((1.18, 0.77), (1.24, 1.18)), ((1.24, 1.18), (1.24, 1.18))
    for x, (start, goal) in enumerate((into, hold)):
        raw = SimpleNamespace(problem=problem, params=None, x=x, lam_x=None, lam_g=None)
        recent.remember(raw, start, goal)
    assert recent.kept(cfg)[0].key == (*hold[0], *hold[1])
    assert recent.is_near(recent.kept(cfg)[0], (1.19, 0.74), into[1])  # the latest is near too
    assert [e.x for e in recent.nearest("robust", (1.19, 0.74), into[1], config=cfg)] == [0]
    assert [e.x for e in recent.nearest("robust", *hold, config=cfg)] == [1]
    assert recent.nearest("robust", (1.05, 0.6), (1.05, 0.6), config=cfg) == []
