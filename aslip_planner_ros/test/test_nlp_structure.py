"""The NLP itself (core.nlp.problem), without solving it: variable and constraint
counts per case layout, rigid cases built the same whatever else is in the
problem, the decision-vector layout and its round trip, the parameter layout.
A constraint added or lost by mistake shows here, not only end to end."""

from __future__ import annotations

import numpy as np
import pytest

from aslip_planner_ros.core.cases import CaseSpec, nlp_params
from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.nlp.problem import N_FIXED_PARAMS, PHASES, build_problem
from aslip_planner_ros.core.simulate import simulate
from aslip_planner_ros.core.solve.solver import plan_step

NODES = (6, 10, 6)  # small, so each build takes a fraction of a second
CONTROL_POINTS = 6
SOFT = CaseSpec(offset=0.0, ground_stiffness=2.0, ground_damping=0.5)


def _robust(*cases, **kw) -> PlannerConfig:
    kw = {"nodes": NODES, "control_points": CONTROL_POINTS, **kw}
    return PlannerConfig(method="robust", disturbances=tuple(cases), **kw)


def _sizes(problem) -> tuple:
    """(variables, constraint rows) of a built NLP, checked against its bounds."""
    nx, ng = problem.nlp["x"].numel(), problem.nlp["g"].numel()
    assert nx == problem.builder.size == len(problem.bounds["lbx"]) == len(problem.bounds["ubx"])
    assert ng == len(problem.bounds["lbg"]) == len(problem.bounds["ubg"])
    return nx, ng


def _case_vars(problem, c: int) -> dict:
    return {k: v[1] for k, v in problem.builder.index.items() if k.startswith(f"c{c}_")}


def test_variable_counts_follow_the_layout():
    """Per case: a leg angle; per phase the body (4 x n), the set point
    (2 x n) and a duration; minimum effort adds the acceleration at each node,
    robust Hermite-Simpson a set point at each stance interval's midpoint, a
    compliant case the ground's deflection at each stance node, a case that
    touches down with an earlier one (equal drop: the soft case at offset 0
    and the nominal) a slack on its goal apex; robust adds
    the shared profile (control points, start set point and rate)."""
    n = sum(NODES)
    per_phase = 6 * n + len(PHASES)
    min_effort = build_problem(PlannerConfig(method="min_effort", nodes=NODES))
    assert _sizes(min_effort)[0] == 1 + per_phase + n
    rigid = 1 + per_phase + 2 * (NODES[1] - 1)
    shared = CONTROL_POINTS + 2
    robust = build_problem(_robust(0.1, -0.1))
    assert _sizes(robust)[0] == shared + 3 * rigid
    soft = build_problem(_robust(0.1, SOFT))
    assert _sizes(soft)[0] == shared + 3 * rigid + NODES[1] + 1
    assert soft.builder.index["c2_goal_slack"][1] == (1, 1)
    assert "c2_stance_deflection" in soft.builder.index
    assert not any("deflection" in k for k in robust.builder.index)
    assert "ctrl_accel" in robust.builder.index
    assert not any(k.endswith("_accel") and k[1].isdigit() for k in robust.builder.index)


def test_each_rigid_case_adds_the_same_block():
    """Adding a rigid case adds the same variables and constraint rows each
    time; a soft case adds more of both; the rigid cases' blocks do not change
    when a soft case joins them."""
    offsets = (0.1, -0.1, 0.05, -0.05)
    sizes = [_sizes(build_problem(_robust(*offsets[:k]))) for k in range(1, 5)]
    steps = {(b[0] - a[0], b[1] - a[1]) for a, b in zip(sizes, sizes[1:])}
    assert len(steps) == 1, sizes
    (dx, dg) = steps.pop()
    assert dx > 0 and dg > 0
    rigid_only, with_soft = (
        build_problem(_robust(0.1, -0.1)),
        build_problem(_robust(0.1, -0.1, SOFT)),
    )
    nx, ng = _sizes(rigid_only)
    sx, sg = _sizes(with_soft)
    assert sx - nx == dx + NODES[1] + 1 and sg - ng > dg
    for c in range(3):
        assert _case_vars(with_soft, c) == _case_vars(rigid_only, c)


def test_the_decision_vector_is_tiled_and_a_case_round_trips():
    problem = build_problem(_robust(0.1, SOFT))
    spans = sorted((sl.start, sl.stop) for sl, _ in problem.builder.index.values())
    assert spans[0][0] == 0 and spans[-1][1] == problem.builder.size
    assert all(a[1] == b[0] for a, b in zip(spans, spans[1:]))  # no gap, no overlap
    rng = np.random.default_rng(3)
    x = rng.normal(size=problem.builder.size)
    for c in range(problem.n_cases):
        case = problem.read_case(x, c)
        y = problem.fill_case(np.zeros_like(x), c, case)
        again = problem.read_case(y, c)
        assert again["theta"] == case["theta"]
        for name in PHASES:
            for key in ("body", "setpoint", "duration", "deflection"):
                np.testing.assert_array_equal(again[name][key], case[name][key])


def test_the_parameter_layout():
    """Start, goal, span and the given leg state, then cases.nlp_params() per
    disturbance case (rigid ground as stiffness 0); cases of another layout
    are refused."""
    cfg = _robust(0.1, SOFT)
    problem = build_problem(cfg)
    p = problem.params((1.1, 1.0), (1.2, 1.1), cfg.cases, span=2.0, leg=(0.9, 0.1))
    names = nlp_params()
    assert problem.nlp["p"].numel() == len(p) == N_FIXED_PARAMS + len(names) * 2
    assert list(p[:N_FIXED_PARAMS]) == [1.1, 1.0, 1.2, 1.1, 2.0, 0.9, 0.1]
    rigid, soft = p[N_FIXED_PARAMS:].reshape(2, len(names))
    assert dict(zip(names, rigid))["offset"] == 0.1
    assert dict(zip(names, rigid))["ground_stiffness"] == 0.0
    assert dict(zip(names, soft))["ground_stiffness"] == 2.0
    with pytest.raises(ValueError, match="layout"):
        problem.params((1.1, 1.0), (1.2, 1.1), _robust(0.1, -0.1).cases)


def test_a_problem_shared_by_case_sets_of_one_layout_solves_the_cases_asked_for():
    """NLPs are cached by layout, the cases' values being parameters: a case
    set solved after another of the same layout is solved at its own values
    (its simulated cases meet the goal), not at those the cached problem
    was built with."""
    first = PlannerConfig(disturbances=(0.03, -0.03))
    second = PlannerConfig(disturbances=(0.1, -0.1))
    assert first.structure_key() == second.structure_key()
    plan_step(first, (1.1, 1.0), (1.15, 1.1))
    plan = plan_step(second, (1.1, 1.0), (1.15, 1.1))
    for d in (0.1, -0.1):
        res = simulate(plan, d)
        assert res.success and max(abs(res.apex_height_error), abs(res.apex_speed_error)) < 1e-4
