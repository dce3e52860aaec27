"""Limits hold over the whole published set point (between nodes, past the
last case, through the braking tail), and a time budget ends a plan call."""

from __future__ import annotations

import time

import numpy as np
import pytest

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.model import ModelParams
from aslip_planner_ros.core.nlp import ipopt
from aslip_planner_ros.core.plan import Plan
from aslip_planner_ros.core.simulate import simulate, simulate_many
from aslip_planner_ros.core.solve.solver import PlanningError, finish, plan_step, plan_step_raw
from aslip_planner_ros.world.samples import wide_pairs

P = ModelParams()
# Pairs of the wide sample drawn with a seed the defaults were not tuned on.
PAIRS = wide_pairs(4, seed=7)


def dense_limits(plan):
    """(smallest r0, largest r0, largest |r0''|) sampled every 1e-4 from the
    apex to well past the plan's end."""
    t = np.arange(0.0, plan.setpoint.t_end + 1.0, 1e-4)
    r0, _, acc = plan.setpoint.evaluate(t)
    return float(r0.min()), float(r0.max()), float(np.abs(acc).max())


@pytest.fixture(scope="module", params=range(len(PAIRS)), ids=lambda i: f"pair{i}")
def pair_plans(request):
    start, goal = PAIRS[request.param]
    return [plan_step(PlannerConfig(method=m), start, goal) for m in ("min_effort", "robust")]


def test_set_point_stays_in_range_everywhere(pair_plans):
    for plan in pair_plans:
        lo, hi, acc = dense_limits(plan)
        assert lo >= P.r0_min - 1e-9 and hi <= P.r0_max + 1e-9, (plan.method, lo, hi)
        assert acc <= P.accel_max + 1e-9, (plan.method, acc)


def test_plan_ends_at_rest_before_the_first_apex(pair_plans):
    """The apex hold: at rest before the first case's apex, after the last
    lift-off (readout.apex_hold), and continuous where its brake begins."""
    for plan in pair_plans:
        sp = plan.setpoint
        assert sp.hold_from is not None and sp.plan_end == sp.hold_from
        assert sp.hold_from > max(c.t_liftoff for c in plan.cases)
        at_rest = sp.breaks[-2]  # the brake's end; the last piece is at rest
        assert at_rest < min(c.duration for c in plan.cases)
        r_end, v_end, a_end = sp.evaluate(sp.t_end)
        later, v_later, a_later = sp.evaluate(sp.t_end + 5.0)
        assert v_end == pytest.approx(0.0, abs=1e-9) and a_later == 0.0
        assert later == pytest.approx(r_end, abs=1e-9)  # the leg holds still
        # No jump where the tail begins: r0 and r0' are continuous there.
        eps = 1e-9
        before = sp.evaluate(sp.plan_end - eps)
        after = sp.evaluate(sp.plan_end + eps)
        assert abs(before[0] - after[0]) < 1e-8 and abs(before[1] - after[1]) < 1e-7


def test_the_simulation_never_leaves_the_leg_range(pair_plans):
    for plan in pair_plans:
        for res in simulate_many(plan):
            assert res.reason != "leg_limit", (plan.method, res.offset)


def test_robust_plans_of_the_wide_sample_reach_their_goal(pair_plans):
    robust = pair_plans[1]
    for res in simulate_many(robust):
        assert res.success, res.reason
        assert max(abs(res.apex_height_error), abs(res.apex_speed_error)) < 1e-3


def test_version_1_plan_files_are_still_read(robust_plan):
    d = robust_plan.to_dict()
    d["format_version"] = 1
    d.pop("fallback")
    d["setpoint"].pop("plan_end")
    plan = Plan.from_dict(d)
    assert plan.fallback == "" and plan.setpoint.plan_end is None
    assert simulate(plan, 0.0).success


# A request no robust plan reaches (as test_faults' LONG): its cold attempts
# run for seconds before the answer, so a 0.2 s budget ends them on a machine
# of any speed; its minimum-effort step exists.
SLOW = ((1.0, 1.5), (1.15, 2.1))


def test_a_budget_ends_a_cold_robust_solve_with_timeout():
    t0 = time.perf_counter()
    with pytest.raises(PlanningError) as err:
        plan_step(PlannerConfig(), *SLOW, budget_s=0.2)
    took = time.perf_counter() - t0
    assert err.value.code == "TIMEOUT" and err.value.fallback is None
    assert took < 0.2 + 1.0, took


def test_a_deadline_keeps_a_feasible_iterate_of_the_robust_nlp():
    """The robust NLP has no cost: an iterate that meets every constraint and
    bound as a solve's success asks (ipopt.SOLVED_VIOLATION) when the deadline
    stops IPOPT is a solution, answered as one (it used to be a TIMEOUT);
    one that does not is still a TIMEOUT. The deadline here has passed before
    the solve starts, so IPOPT stops at its first iterate, the start given."""
    cfg = PlannerConfig()
    start, goal = (1.1, 1.0), (1.15, 1.1)
    _, solved = plan_step_raw(cfg, start, goal)
    rng = np.random.default_rng(5)
    noise = rng.standard_normal(solved.x.size)
    lam = (np.zeros_like(solved.lam_x), np.zeros_like(solved.lam_g))
    for scale, kept in ((1e-8, True), (1e-3, False)):
        passed = ipopt.Deadline(1e-9)
        time.sleep(0.001)
        x0 = solved.x + scale * noise
        raw = ipopt.solve(cfg, solved.params, x0, lam=lam, mode=ipopt.WARM, deadline=passed)
        assert raw.stats.success is kept, raw.stats
        if not kept:
            assert raw.stats.status == "User_Requested_Stop"
            assert ipopt.solve_failure(raw.stats, "", "").code == "TIMEOUT"
            continue
        assert raw.stats.status == ipopt.FEASIBLE_AT_DEADLINE
        assert cfg.tol < raw.stats.constraint_violation < ipopt.SOLVED_VIOLATION
        plan = finish(cfg, raw, start, goal)
        for offset in (-0.1, -0.05, 0.0, 0.05, 0.1):
            r = simulate(plan, offset)
            assert r.success and max(abs(r.apex_height_error), abs(r.apex_speed_error)) < 1e-3


class _GivesWayOnce(ipopt.Monitor):
    """Asks the solve to pause once, at its `after`-th question, and runs
    work (another plan, on the same solvers) at that pause."""

    def __init__(self, after: int, work):
        self.asked, self.after, self.work = 0, after, work
        self.paused_at, self.done = None, []

    def gives_way(self) -> bool:
        self.asked += 1
        return self.paused_at is None and self.asked > self.after

    def checkpoint(self) -> None:
        if self.gives_way():
            self.paused_at = self.asked
            with ipopt.monitored(ipopt.Monitor()):  # its own, as a solver process's urgent job
                self.done.append(self.work())


def test_a_solve_paused_for_urgent_work_resumes_to_a_solution():
    """A solver process's urgent job runs at a pause of the job it interrupts
    (process.child): IPOPT is stopped, the work solves with the very same
    solvers, and the stopped solve runs again. Both plans must be plans:
    every constraint met, and simulated, the goal apex reached at each
    ground offset within the 1e-3 the plans are held to."""
    cfg = PlannerConfig()
    paused, other = ((1.0, 1.2), (1.1, 1.6)), ((1.1, 1.0), (1.15, 1.1))
    monitor = _GivesWayOnce(5, lambda: plan_step_raw(cfg, *other))
    with ipopt.monitored(monitor):
        plan, raw = plan_step_raw(cfg, *paused)
    assert monitor.paused_at is not None and len(monitor.done) == 1
    assert raw.stats.success and raw.stats.constraint_violation <= ipopt.SOLVED_VIOLATION
    for (start, goal), got in ((paused, plan), (other, monitor.done[0][0])):
        assert tuple(got.start) == start and tuple(got.goal) == goal
        for offset in (-0.1, -0.05, 0.0, 0.05, 0.1):
            r = simulate(got, offset)
            assert r.success, (start, goal, offset, r.reason)
            assert max(abs(r.apex_height_error), abs(r.apex_speed_error)) < 1e-3


def test_a_timeout_can_carry_a_flagged_min_effort_fallback():
    with pytest.raises(PlanningError) as err:
        plan_step(PlannerConfig(), *SLOW, budget_s=0.2, fallback="min_effort")
    plan = err.value.fallback
    assert err.value.code == "TIMEOUT"
    assert plan is not None and plan.fallback == "min_effort" and plan.method == "min_effort"
    assert Plan.from_dict(plan.to_dict()).fallback == "min_effort"
    res = simulate(plan, 0.0)
    assert res.success and abs(res.apex_speed_error) < 1e-3


def test_a_budget_that_suffices_changes_nothing(robust_plan):
    plan = plan_step(PlannerConfig(), (1.1, 1.0), (1.1, 1.0), budget_s=60.0, fallback="min_effort")
    assert plan.fallback == "" and plan.method == "robust"
    assert plan.setpoint.accel_coeffs == robust_plan.setpoint.accel_coeffs


@pytest.mark.parametrize(
    "kwargs", [{"budget_s": -1.0}, {"budget_s": float("nan")}, {"fallback": "anything"}]
)
def test_bad_budget_or_fallback_is_rejected(kwargs):
    with pytest.raises(PlanningError) as err:
        plan_step(PlannerConfig(), (1.1, 1.0), (1.1, 1.0), **kwargs)
    assert err.value.code == "INVALID_PARAMETERS"
