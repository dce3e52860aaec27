"""The pieces of planning against the clock (no ROS): the apex hold, the
handover of plans mid-step, the touchdown deadline, predictions and warm
starts from recent solutions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aslip_planner_ros.core import simulate as simulate_module
from aslip_planner_ros.core.clock.handover import handed_over, jump, plan_join
from aslip_planner_ros.core.clock.prediction import INTERIM_TOLERANCE, Prediction, Tolerance
from aslip_planner_ros.core.clock.timing import earliest_touchdown
from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.model import ModelParams
from aslip_planner_ros.core.plan import SetpointProfile
from aslip_planner_ros.core.simulate import default_offsets, simulate
from aslip_planner_ros.core.solve.recent import RecentSolutions
from aslip_planner_ros.core.solve.solver import plan_step, plan_step_raw
from aslip_planner_ros.world.samples import wide_pairs

P = ModelParams()
# A pair of the wide sample drawn with a seed the defaults were not tuned on.
((START, GOAL),) = wide_pairs(1, seed=23)
LEG = (0.9, 0.0)


@pytest.fixture(scope="module")
def plans():
    held = plan_step(PlannerConfig(), START, GOAL, leg=LEG)
    free = plan_step(PlannerConfig(apex_leg_hold=False), START, GOAL, leg=LEG)
    return held, free


def test_every_apex_sees_the_held_leg_and_the_body_is_unchanged(plans):
    held, free = plans
    r_held, v_held = held.setpoint.held_leg
    assert v_held == 0.0 and P.r0_min <= r_held <= P.r0_max
    for d in default_offsets(13, 0.12):  # beyond the cases' +-0.1 too
        a, b = simulate(held, d), simulate(free, d)
        assert a.success and b.success, (d, a.reason, b.reason)
        r, v, acc = held.setpoint.evaluate(a.t_apex)
        assert abs(r - r_held) < 1e-12 and abs(v) < 1e-12 and acc == 0.0, d
        # The hold acts in the ascending flight only: the body does not see it.
        assert a.apex_height == pytest.approx(b.apex_height, abs=1e-8)
        assert a.apex_speed == pytest.approx(b.apex_speed, abs=1e-8)
    # Without the hold the leg state at the apex differs from case to case.
    leg_at = [free.setpoint.evaluate(c.duration)[0] for c in free.cases]
    assert np.ptp(leg_at) > 1e-3
    # The hold keeps the set point's limits over the whole published profile.
    t = np.arange(0.0, held.setpoint.t_end + 1.0, 1e-4)
    r0, _, a = held.setpoint.evaluate(t)
    assert r0.min() >= P.r0_min - 1e-9 and r0.max() <= P.r0_max + 1e-9
    assert np.abs(a).max() <= P.accel_max + 1e-9


def test_every_plan_holds_the_same_leg_at_its_apex_so_a_step_answers_after_any_plan():
    """apex_hold_length: plans of other pairs, from other leg states, all come
    to rest at r* before every apex (ground offsets beyond the cases' too),
    within the set point's range and acceleration limit over the whole
    published profile; so the step solved after one of them answers the apex
    that another one reaches, with the leg state it holds."""
    cfg = PlannerConfig()
    r_star = cfg.apex_hold_length
    pairs = wide_pairs(3, seed=47)  # pairs the choice of r* was not made on
    goal = pairs[0][1]
    plans = [
        plan_step(cfg, s, goal, leg=leg) for (s, _), leg in zip(pairs, (None, LEG, (0.6, 0.0)))
    ]
    for plan in plans:
        sp = plan.setpoint
        assert sp.held_leg == pytest.approx((r_star, 0.0), abs=1e-12)
        for d in default_offsets(7, 0.12):
            res = simulate(plan, d)
            assert res.success, (d, res.reason)
            r, v, acc = sp.evaluate(res.t_apex)
            assert abs(r - r_star) < 1e-12 and abs(v) < 1e-12 and acc == 0.0
        t = np.arange(0.0, sp.t_end + 1.0, 1e-4)
        r0, _, a = sp.evaluate(np.union1d(t, np.asarray(sp.breaks[1:]) - 1e-9))
        assert r0.min() >= P.r0_min - 1e-9 and r0.max() <= P.r0_max + 1e-9
        assert np.abs(a).max() <= P.accel_max + 1e-9
    # The step prepared after the first plan answers where the others arrive.
    pred = Prediction.of(plans[0], goal)
    for plan in plans[1:]:
        assert pred.holds(tuple(plan.goal), plan.setpoint.held_leg, goal, Tolerance())
    # Without one held length, each plan holds the leg where it has it. (Of
    # the first two pairs: the third, 0.82 sqrt(g l0) faster in one step,
    # beyond the step bounds, solves with the hold above on every machine
    # but not under the old rule on all: 500 iterations on an AMD EPYC.)
    old_rule = PlannerConfig(apex_hold_length=0.0)
    own = [plan_step(old_rule, s, goal).setpoint for s, _ in pairs[:2]]
    assert np.ptp([sp.held_leg[0] for sp in own]) > 1e-3


def test_a_plan_from_a_resting_leg_rests_first_and_steps_as_without_the_rest(plans, monkeypatch):
    held, _ = plans
    leg = held.setpoint.held_leg
    rested = plan_step(PlannerConfig(), GOAL, GOAL, leg=leg)
    plain = plan_step(PlannerConfig(start_hold=0.0), GOAL, GOAL, leg=leg)
    sp, t_rest = rested.setpoint, rested.setpoint.rest_until
    first_touchdown = min(c.t_touchdown for c in rested.cases)
    assert PlannerConfig().start_hold / 3 - 1e-12 <= t_rest < first_touchdown
    r, v, _ = sp.evaluate(np.linspace(0.0, t_rest, 50))
    assert np.all(r == leg[0]) and np.all(v == 0.0)
    assert np.all(sp.evaluate(np.linspace(0.0, t_rest, 50, endpoint=False))[2] == 0.0)
    assert abs(sp.evaluate(t_rest + 0.02)[1]) > 0.0  # and it moves on after
    assert plain.setpoint.rest_until == 0.0
    # Samples at the profile's breaks (as published) carry the same rest.
    t = np.union1d(np.arange(0.0, sp.t_end, 0.04), sp.breaks)
    r, v, _ = sp.evaluate(t)
    assert SetpointProfile.from_samples(t, r, v).rest_until == pytest.approx(t_rest, abs=1e-12)
    # The rest ends before any case's touchdown: every case steps as without it.
    # The flights differ in the leg's path, so in the integrator's steps: at
    # the default tolerances (rtol 1e-10) the apexes differ by up to 2.4e-8,
    # each as far from a tighter integration; at rtol 1e-12, by up to 2.4e-9.
    monkeypatch.setattr(simulate_module, "RTOL", 1e-12)
    monkeypatch.setattr(simulate_module, "ATOL", 1e-14)
    for c in plain.cases:
        a, b = simulate(rested, c.offset), simulate(plain, c.offset)
        assert a.success and b.success
        assert a.t_touchdown == pytest.approx(b.t_touchdown, abs=1e-10)
        assert a.apex_height == pytest.approx(b.apex_height, abs=1e-8)
        assert a.apex_speed == pytest.approx(b.apex_speed, abs=1e-8)


def test_a_handover_continues_the_plan_in_force_until_the_new_one_arrives(plans):
    held, _ = plans
    shift = held.nominal.duration
    nxt = plan_step(PlannerConfig(), GOAL, GOAL, leg=held.setpoint.held_leg)
    cont = handed_over(held, shift, None, math.inf, GOAL, GOAL)
    t = np.linspace(0.0, 2.0, 50)
    np.testing.assert_array_equal(
        cont.setpoint.evaluate(t)[0], held.setpoint.evaluate(t + shift)[0]
    )
    # From the apex, a new plan in force at once runs as that plan alone.
    at_once = handed_over(held, shift, nxt, 0.0, GOAL, GOAL)
    a, b = simulate(at_once, 0.03), simulate(nxt, 0.03)
    assert a.success and a.apex_height == pytest.approx(b.apex_height, abs=1e-10)
    assert jump(held, shift, nxt, 0.0) == pytest.approx((0.0, 0.0), abs=1e-12)
    # Arriving 0.1 after the apex, it takes over there: the set point jumps by
    # what the new plan moved meanwhile, and the angle at touchdown is its own.
    late = handed_over(held, shift, nxt, 0.1, GOAL, GOAL)
    dr, _ = jump(held, shift, nxt, 0.1)
    r_new = nxt.setpoint.evaluate(0.1)[0]
    assert dr == pytest.approx(r_new - held.setpoint.held_leg[0], abs=1e-12)
    res = simulate(late, 0.0)
    assert res.touchdown_angle == pytest.approx(float(nxt.touchdown.angle(res.t_touchdown)))


def test_a_late_plan_joins_within_the_actuator_limit_and_steps_as_itself(plans):
    """A plan that arrives after the set point in force has moved (the step
    prepared from the apex runs; the answer for a new goal comes later) takes
    over by a join: the set point and its rate are continuous at the
    handover, |r0''| stays within accel_max over the whole step where the join
    says so, the join ends before the new plan's earliest touchdown, and from
    there the set point is the new plan's, so on every ground offset of the
    range the step is the new plan's (the leg is massless in flight)."""
    held, _ = plans
    limit = PlannerConfig().model.accel_max
    leg = held.setpoint.held_leg
    running = plan_step(PlannerConfig(), GOAL, GOAL, leg=leg)
    other = (GOAL[0] - 0.05, GOAL[1] - 0.2)  # the goal changed at this apex
    new = plan_step(PlannerConfig(), GOAL, other, leg=leg)
    first_td = float(new.touchdown.times[0])
    t = np.linspace(0.0, first_td, 4001)
    within = 0
    for t_switch in np.linspace(0.2, 0.9, 8) * first_td:
        join = plan_join(running, 0.0, new, t_switch, limit)
        dr, dv = jump(running, 0.0, new, t_switch)
        assert (join.dr, join.dv) == pytest.approx((-dr, -dv), abs=1e-12)
        assert abs(dr) > 1e-4  # the set point in force has moved away from the new one
        step = handed_over(running, 0.0, new, t_switch, GOAL, other, join)
        r, v, _ = step.setpoint.evaluate(np.array([t_switch - 1e-9, t_switch]))
        assert r[1] == pytest.approx(r[0], abs=1e-8) and v[1] == pytest.approx(v[0], abs=1e-6)
        assert 0.0 < join.duration and t_switch + join.duration <= first_td + 1e-12
        after = np.linspace(t_switch + join.duration, first_td + 0.5, 50)
        np.testing.assert_array_equal(
            step.setpoint.evaluate(after)[0], new.setpoint.evaluate(after)[0]
        )
        window = np.linspace(t_switch, t_switch + join.duration, 2001)[:-1]
        in_join = np.abs(step.setpoint.evaluate(window)[2]).max()
        assert in_join == pytest.approx(join.peak_accel, rel=1e-3)
        peak = np.abs(step.setpoint.evaluate(t)[2]).max()
        if join.within_limit:
            within += 1
            assert peak <= limit + 1e-6, (t_switch, join)
        for offset in default_offsets(11):  # the same step to the integrator's tolerance
            a_run, b_run = simulate(step, offset), simulate(new, offset)
            assert a_run.success and b_run.success
            assert a_run.apex_height == pytest.approx(b_run.apex_height, abs=1e-6)
            assert a_run.apex_speed == pytest.approx(b_run.apex_speed, abs=1e-6)
    assert within >= 3  # the early handovers join within the limit
    # At the earliest touchdown or after it there is no flight left: at once.
    assert plan_join(running, 0.0, new, first_td, limit).duration == 0.0


def test_the_touchdown_deadline():
    # A straight leg of 0.9 from an apex at 1.1 reaches ground 0.1 higher after
    # a fall of 0.1: t = sqrt(2 * 0.1).
    assert earliest_touchdown(1.1, (0.9, 0.0), 0.1) == pytest.approx(math.sqrt(0.2), abs=1e-9)
    assert earliest_touchdown(1.1, (0.9, 0.0), 0.25) == 0.0  # the foot is there already
    # A leg that is still growing lands earlier, never later.
    assert earliest_touchdown(1.1, (0.9, 0.5), 0.1) < earliest_touchdown(1.1, (0.9, 0.0), 0.1)


def test_a_prediction_answers_only_what_it_predicted(plans):
    held, free = plans
    pred = Prediction.of(held, GOAL)
    assert pred.start == tuple(held.goal) and pred.leg == held.setpoint.held_leg
    assert Prediction.of(free, GOAL) is None  # no hold: the next leg state is unknown
    tol = Tolerance()
    assert pred.holds(pred.start, pred.leg, GOAL, tol)
    near = (pred.start[0] + 0.5 * tol.height, pred.start[1] - 0.5 * tol.speed)
    assert pred.holds(near, pred.leg, GOAL, tol)
    assert not pred.holds((pred.start[0] + 2 * tol.height, pred.start[1]), pred.leg, GOAL, tol)
    assert not pred.holds(pred.start, (pred.leg[0] + 1e-4, 0.0), GOAL, tol)
    assert not pred.holds(pred.start, None, GOAL, tol)
    assert not pred.holds(pred.start, pred.leg, (GOAL[0], GOAL[1] + 0.1), tol)  # goal changed
    dh, dv, dr, _ = pred.errors(near, pred.leg)
    assert (dh, dv, dr) == pytest.approx((0.5 * tol.height, -0.5 * tol.speed, 0.0))


def test_the_next_step_warm_starts_from_the_last_solution(plans):
    held, _ = plans
    recent = RecentSolutions()
    cfg = PlannerConfig()
    _, first = plan_step_raw(cfg, START, GOAL, recent, leg=LEG)
    assert not first.stats.warm_start
    recent.remember(first, START, GOAL)
    near = (GOAL[0] + 0.01, GOAL[1] - 0.05)
    plan, raw = plan_step_raw(cfg, GOAL, near, recent, leg=held.setpoint.held_leg)
    assert raw.stats.warm_start and raw.stats.success
    assert all(simulate(plan, d).success for d in (-0.1, 0.0, 0.1))
    # Far from the last solution's start and goal: solved cold.
    far = (GOAL[0] - 0.12, GOAL[1])
    _, raw = plan_step_raw(cfg, GOAL, far, recent, leg=held.setpoint.held_leg)
    assert raw.stats.success and not raw.stats.warm_start


def test_a_prepared_step_is_safe_from_any_start_within_the_interim_tolerance():
    """The interim answer's tolerance, checked on wide pairs other than the
    ones it was chosen on: from every corner of INTERIM_TOLERANCE around the
    planned start, on ground offsets across +-0.08, the independent
    simulation reaches an apex (no fall); and a start-height error alone
    within 0.02 is a ground offset the cases cover (apex errors below 1e-3)."""
    cfg = PlannerConfig()
    tol = INTERIM_TOLERANCE
    for start, goal in wide_pairs(3, seed=91):
        plan = plan_step(cfg, start, goal, leg=(0.95, 0.0))
        for dh in (-tol.height, 0.0, tol.height):
            for dv in (-tol.speed, 0.0, tol.speed):
                for offset in (-0.08, 0.0, 0.08):
                    r = simulate(plan, offset, start_error=(dh, dv))
                    assert r.success, (start, goal, dh, dv, offset, r.reason)
        for dh in (-0.02, 0.02):
            for offset in (-0.08, 0.08):
                r = simulate(plan, offset, start_error=(dh, 0.0))
                assert r.success and max(abs(r.apex_height_error), abs(r.apex_speed_error)) < 1e-3


def test_goal_delays_count_the_steps_until_each_goal_is_met():
    from types import SimpleNamespace

    from aslip_planner_ros.tools.bag_report import goal_delays

    def step(goal, apex):
        return SimpleNamespace(
            goal_height_m=goal[0],
            goal_speed_mps=goal[1],
            apex_height_m=apex[0],
            apex_speed_mps=apex[1],
        )

    a, b, c = (1.1, 3.0), (1.2, 3.5), (1.0, 2.0)
    near_b = (1.2 + 5e-4, 3.5 - 2e-3)  # within 1e-3 m and 3.1e-3 m/s
    steps = [
        step(a, a),  # met by its first step: 1
        step(b, (1.15, 3.2)),  # a split goal: met by its second step: 2
        step(b, near_b),
        step(c, (1.1, 2.5)),  # changed before it was met
        step(a, (1.1 + 2e-3, 3.0)),  # 2e-3 m off: not met
        step(a, (None, None)),  # a fall: no apex
    ]
    assert goal_delays(steps) == {
        "goals": 4,
        "goals_met": 2,
        "goal_delay_median": 1.5,
        "goal_delay_max": 2,
    }
