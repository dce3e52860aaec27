"""Between the cases: the offset sweep, and robust plans accurate at every
ground offset in their range, not only at the five they were built on."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aslip_planner_ros.core.cases import CaseSpec, case_set
from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.methods.robust import TOUCHDOWN_CURVATURE, touchdown_chain
from aslip_planner_ros.core.nlp import ipopt
from aslip_planner_ros.core.simulate import default_offsets, simulate
from aslip_planner_ros.core.solve.solver import plan_step
from aslip_planner_ros.core.sweep import (
    APEX_ERROR_AIM,
    OffsetSweep,
    apex_error,
    offset_sweep,
    summary,
    sweep_offsets,
    sweep_range,
)

# Wide pairs of the envelope: a fast climb, a one-step speed-up of 0.6 from
# height 1.0 and the steady gait at the envelope's low height and top speed
# (largest errors between the cases here 4e-5, 9e-5, 1.5e-4: margins that
# another solver path keeps; the envelope's low corner, 7e-4 here, does not
# belong in a test that must hold on any machine).
WIDE = [
    ((1.15, 1.5), (1.3, 1.5)),
    ((1.0, 0.9), (1.15, 1.5)),
    ((1.0, 1.5), (1.0, 1.5)),
]
# The envelope's low corner: where the cases' angles curve the most.
LOW_CORNER = ((1.027, 0.66), (1.0, 0.588))
BOUNDED = PlannerConfig(touchdown_curvature=TOUCHDOWN_CURVATURE)


def _angle_curvatures(plan):
    """Second divided differences of the cases' touchdown angles over their
    ground offsets (ground-height cases: the drop is minus the offset)."""
    cs = sorted(plan.cases, key=lambda c: c.offset)
    d = np.array([c.offset for c in cs])
    a = np.array([c.theta for c in cs])
    return np.diff(np.diff(a) / np.diff(d)) * 2 / (d[2:] - d[:-2])


def test_the_sweep_holds_the_study_offsets_and_reuses_runs_given(robust_plan):
    offs = sweep_offsets()
    assert len(offs) == 21 and set(default_offsets()) <= set(offs)
    assert sweep_range(robust_plan) == pytest.approx(0.1)
    # A run given is read, not simulated again: a fall given at 0.03 stays one.
    fell = simulate(robust_plan, 0.03)
    fell.success = False
    sweep = offset_sweep(robust_plan, known=[fell])
    assert sweep.falls == 1 and sweep.worst_offset == pytest.approx(0.03)
    assert math.isinf(sweep.largest)
    assert OffsetSweep.from_record(sweep.record()).apex_errors == sweep.apex_errors
    # The others are this plan's own runs.
    i = offs.index(-0.07)
    assert sweep.apex_errors[i] == apex_error(simulate(robust_plan, -0.07))
    summ = summary([sweep, offset_sweep(robust_plan)])
    assert summ["plans"] == 2 and summ["falls"] == 1 and summ["plans_over_aim"] == 1
    with pytest.raises(ValueError, match="at least 2"):
        sweep_offsets(1)


@pytest.mark.parametrize("start, goal", WIDE)
def test_wide_robust_plans_meet_the_aim_at_every_offset_in_their_range(start, goal):
    plan = plan_step(PlannerConfig(), start, goal)
    sweep = offset_sweep(plan)
    assert sweep.falls == 0
    assert sweep.largest < APEX_ERROR_AIM, dict(zip(sweep.offsets, sweep.apex_errors))


def test_the_curvature_bound_holds_in_the_published_plan():
    plan = plan_step(BOUNDED, *LOW_CORNER)
    assert plan.config["method_options"]["robust"]["touchdown_curvature"] == TOUCHDOWN_CURVATURE
    assert np.abs(_angle_curvatures(plan)).max() <= TOUCHDOWN_CURVATURE + 1e-6
    # Every case of the plan still meets its goal in simulation, none falls between.
    sweep = offset_sweep(plan)
    assert sweep.falls == 0
    for case in plan.cases:
        i = sweep.offsets.index(round(case.offset, 12))
        assert sweep.apex_errors[i] < 1e-4


def test_the_chain_is_the_ground_height_cases_in_drop_order():
    base = PlannerConfig()
    cfg = base.with_(disturbances=case_set("all", base.model))
    chain = touchdown_chain(cfg.cases)
    drops = [cfg.cases[i].touchdown_key()[0] for i in chain]
    assert drops == sorted(drops) and len(set(drops)) == len(drops)
    for i in chain:  # rigid, no speed error, a touchdown of its own
        spec = cfg.cases[i]
        assert not spec.compliant and spec.start((0.0, 0.0))[1] == 0.0
    # It is every case that touches down at a time of its own and flies like
    # the nominal one: here the nominal and the four ground-height cases.
    heights = {i for i, c in enumerate(cfg.cases) if c == CaseSpec(offset=c.ground_height)}
    assert set(chain) == heights and len(chain) == 5
    assert cfg.with_(touchdown_curvature=2.0).touchdown_chain_used == (2.0, chain)
    assert cfg.touchdown_chain_used == ()  # off by default
    # Offsets in another order are another NLP: the rows follow the order.
    order = tuple(CaseSpec(offset=d) for d in (-0.1, 0.05, -0.05, 0.1))
    assert BOUNDED.with_(disturbances=order).structure_key() != BOUNDED.structure_key()
    assert base.with_(disturbances=order).structure_key() == base.structure_key()


def test_without_the_bound_the_nlp_has_none_of_its_rows():
    with_rows = ipopt.problem_for(BOUNDED)
    without = ipopt.problem_for(PlannerConfig())
    # One row per three neighbours of the five ground-height cases.
    assert with_rows.nlp["g"].numel() - without.nlp["g"].numel() == 3
    assert PlannerConfig(touchdown_curvature=0.0).touchdown_chain_used == ()
    with pytest.raises(ValueError, match="touchdown_curvature"):
        PlannerConfig(touchdown_curvature=-1.0).validate()
