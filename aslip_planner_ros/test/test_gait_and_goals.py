"""Gait figures and limits, goals beyond one step, terrain and goal schedules."""

import math

import numpy as np
import pytest

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.gait import GaitLimits
from aslip_planner_ros.core.plan import Plan
from aslip_planner_ros.core.requests import ErrorCode, PlanningError
from aslip_planner_ros.core.simulate import simulate, simulate_many
from aslip_planner_ros.core.solve import sequence
from aslip_planner_ros.core.solve.sequence import StepBounds, end_leg, plan_sequence, steps_needed
from aslip_planner_ros.core.solve.solver import plan_step
from aslip_planner_ros.world import terrain
from aslip_planner_ros.world.schedule import GoalSchedule, ScheduleError, random_schedule

from .conftest import STEADY

LEG = (0.8, 0.0)
# How far the dense simulation may pass a limit imposed at the collocation
# points (their interpolation error; apex errors are of the same order).
BETWEEN_NODES = 1e-3


def _worst_simulated(plan):
    runs = simulate_many(plan)
    assert all(r.success for r in runs), [r.reason for r in runs]
    return runs


def test_gait_figures_match_the_simulation_and_survive_the_plan_file(robust_plan, tmp_path):
    w = robust_plan.gait["worst"]
    per_case = robust_plan.gait["cases"]
    assert len(per_case) == len(robust_plan.cases)
    assert w["peak_leg_force"] == max(c["peak_leg_force"] for c in per_case)
    # Each case's figures from its nodes agree with its simulated stance.
    for case, fig in zip(robust_plan.cases, per_case):
        res = simulate(robust_plan, case.offset)
        assert res.peak_leg_force == pytest.approx(fig["peak_leg_force"], rel=5e-3)
        assert res.min_leg_length == pytest.approx(fig["min_leg_length"], abs=1e-3)
        assert res.max_compression == pytest.approx(fig["max_compression"], abs=1e-3)
        assert res.max_compression > 0 and res.min_leg_length < 1.0
    robust_plan.save(tmp_path / "p.json")
    assert Plan.load(tmp_path / "p.json").gait == robust_plan.gait


def test_a_leg_length_limit_makes_a_less_crouched_robust_gait():
    free = plan_step(PlannerConfig(), *STEADY, leg=LEG)
    limited = plan_step(PlannerConfig(limits=GaitLimits(min_leg_length=0.65)), *STEADY, leg=LEG)
    assert free.gait["worst"]["min_leg_length"] < 0.6  # the limit binds
    assert limited.gait["worst"]["min_leg_length"] >= 0.65 - 1e-6
    runs = _worst_simulated(limited)
    assert min(r.min_leg_length for r in runs) >= 0.65 - BETWEEN_NODES
    assert max(max(abs(r.apex_height_error), abs(r.apex_speed_error)) for r in runs) < 1e-3


def test_force_and_compression_limits_hold_in_every_case():
    limits = GaitLimits(max_leg_force=5.5, max_compression=0.27)
    plan = plan_step(PlannerConfig(method="min_effort", limits=limits), *STEADY, leg=LEG)
    w = plan.gait["worst"]
    assert w["peak_leg_force"] <= 5.5 + 1e-6 and w["max_compression"] <= 0.27 + 1e-6
    res = simulate(plan, 0.0)
    assert res.success
    assert res.peak_leg_force <= 5.5 + BETWEEN_NODES * 10  # [m g]: force is k = 20 x length
    assert res.max_compression <= 0.27 + BETWEEN_NODES


def test_a_preferred_apex_leg_pulls_the_leg_state_towards_it():
    plain = plan_step(PlannerConfig(method="min_effort"), *STEADY)
    liked = plan_step(
        PlannerConfig(method="min_effort", limits=GaitLimits(apex_leg_length=0.7)), *STEADY
    )
    r_plain, r_liked = plain.setpoint.r0_start, liked.setpoint.r0_start  # free leg: periodic
    assert abs(r_liked - 0.7) < 0.5 * abs(r_plain - 0.7)
    assert simulate(liked, 0.0).success


@pytest.mark.parametrize(
    "limits",
    [
        GaitLimits(min_leg_length=1.0),
        GaitLimits(max_leg_force=-1.0),
        GaitLimits(apex_leg_length=0.2),
    ],
)
def test_out_of_range_limits_are_refused(limits):
    with pytest.raises(PlanningError) as err:
        plan_step(PlannerConfig(limits=limits), *STEADY)
    assert err.value.code == ErrorCode.INVALID_PARAMETERS


def test_steps_needed_and_waypoints():
    b = StepBounds(0.15, 0.6)
    assert steps_needed((1.1, 1.0), (1.1, 1.0), b) == 1
    assert steps_needed((1.1, 0.6), (1.1, 1.2), b) == 1  # exactly the bound
    assert steps_needed((1.1, 0.6), (1.1, 1.4), b) == 2
    assert steps_needed((1.0, 1.0), (1.31, 1.0), b) == 3
    assert sequence.waypoint((1.1, 0.6), (1.1, 1.4), 2) == pytest.approx((1.1, 1.0))


def test_a_far_goal_is_reached_in_robust_steps_that_continue_each_other():
    plans = plan_sequence(PlannerConfig(), (1.1, 0.6), (1.1, 1.4), leg=(0.9, 0.0))
    assert [p.steps_to_goal for p in plans] == [2, 1]
    assert plans[0].goal == pytest.approx((1.1, 1.0)) and plans[1].goal == (1.1, 1.4)
    assert all(p.final_goal == (1.1, 1.4) and p.start_leg == "given" for p in plans)
    sp = plans[1].setpoint
    assert (sp.r0_start, sp.dr0_start) == pytest.approx(end_leg(plans[0]), abs=1e-9)
    for p in plans:
        runs = _worst_simulated(p)
        assert max(max(abs(r.apex_height_error), abs(r.apex_speed_error)) for r in runs) < 1e-3


def test_a_step_that_does_not_solve_is_split_further(monkeypatch):
    asked = []

    def fake(config, start, goal, library, budget, fallback, leg, leg_reset=True):
        asked.append((goal, leg_reset))
        if abs(goal[1] - start[1]) > 0.3:
            raise PlanningError(ErrorCode.INFEASIBLE, "too far")
        return Plan("robust", start, goal, None, None), None

    monkeypatch.setattr(sequence, "plan_step_raw", fake)
    plan, _ = sequence.plan_towards(PlannerConfig(), (1.1, 0.6), (1.1, 1.4), leg=LEG)
    assert plan.steps_to_goal == 3 and plan.goal == pytest.approx((1.1, 0.6 + 0.8 / 3))
    assert [leg_reset for _, leg_reset in asked] == [False, False]  # no leg reset on the way
    with pytest.raises(
        PlanningError
    ) as err:  # beyond EXTRA_STEPS: the last error, after a reset try
        sequence.plan_towards(PlannerConfig(), (1.1, 0.5), (1.1, 3.0), leg=LEG)
    assert err.value.code == ErrorCode.INFEASIBLE and asked[-1][1] is True


def test_terrain_profiles():
    st = terrain.stairs(0.08, 3.0, 2, start=5.0, landing=4.0)
    assert [st.at(x) for x in (0.0, 4.99, 5.0, 7.9, 8.0, 11.0, 12.0, 15.0, 20.0)] == pytest.approx(
        [0, 0, 0.08, 0.08, 0.16, 0.16, 0.16, 0.08, 0.0]
    )
    rp = terrain.ramp(0.05, 10.0, start=5.0, plateau=2.0)
    assert rp.at(10.0) == pytest.approx(0.25) and rp.at(16.0) == pytest.approx(0.5)
    assert rp.at(22.0) == pytest.approx(0.25) and rp.at(100.0) == 0.0
    mixed = terrain.mixed(200.0)
    assert mixed.x[-1] >= 200.0 and max(mixed.height) == pytest.approx(0.28)  # 4 x 7 cm
    for x0 in np.linspace(0.0, 3.5, 8):  # footholds a stride of 3.5 m apart
        steps = np.diff([mixed.at(x) for x in np.arange(x0, 200, 3.5)])
        assert np.max(np.abs(steps)) <= 0.07 + 1e-12
    with pytest.raises(terrain.TerrainError):
        terrain.Profile((0.0, -1.0), (0.0, 0.0))
    assert max(terrain.make("stairs").height) == pytest.approx(0.21)  # default: 3 x 7 cm
    assert max(terrain.make("ramp").height) == pytest.approx(0.24)  # 2 % over 12 m
    with pytest.raises(terrain.TerrainError):
        terrain.make("stairs", [0.1])
    with pytest.raises(terrain.TerrainError):
        terrain.make("lava")


def test_recorded_profile_file(tmp_path):
    f = tmp_path / "ground.txt"
    f.write_text("# x height\n0, 0\n2.0 0.0\n2.0 0.05   # a kerb\n6 0.05\n")
    prof = terrain.load(f)
    assert prof.at(1.99) == 0.0 and prof.at(2.0) == 0.05 and prof.at(50.0) == 0.05
    (tmp_path / "bad.txt").write_text("0 0\n1 one\n")
    with pytest.raises(terrain.TerrainError, match="bad.txt:2"):
        terrain.load(tmp_path / "bad.txt")
    with pytest.raises(terrain.TerrainError, match="cannot read"):
        terrain.load(tmp_path / "missing.txt")


def test_a_step_lands_on_the_height_under_its_foot(min_effort_plan):
    flat = simulate(min_effort_plan, 0.0)
    foot = flat.foot_x
    for edge, expected in ((foot - 0.3, 0.05), (foot + 0.3, 0.0)):
        prof = terrain.Profile((edge, edge), (0.0, 0.05))

        def run_at(offset):
            r = simulate(min_effort_plan, offset)
            return r, r.foot_x

        res, offset, foothold = terrain.land(prof, run_at, 0.0, 0.0)
        assert offset == pytest.approx(expected) and foothold == pytest.approx(expected)
        assert prof.at(res.foot_x) == pytest.approx(offset)  # consistent with where it landed
        assert res.success
    # A bump adds to the step's offset, not to the profile's height under the foot.
    res, offset, under_foot = terrain.land(prof, run_at, 0.0, 0.0, extra=0.01)
    assert under_foot == pytest.approx(prof.at(res.foot_x))
    assert offset == pytest.approx(under_foot + 0.01)


def test_goal_schedules():
    fixed = GoalSchedule("fixed", (1.1, 3.0))
    assert fixed.at(0) == fixed.at(99) == (1.1, 3.0)
    sch = GoalSchedule.from_flat([2, 1.1, 1.9, 3, 1.2, 4.4])
    assert [sch.at(k) for k in (0, 1, 2, 4, 5, 50)] == [
        (1.1, 1.9),
        (1.1, 1.9),
        (1.2, 4.4),
        (1.2, 4.4),
        (1.2, 4.4),
        (1.2, 4.4),
    ]
    assert sch.length == 5
    ramp = GoalSchedule("ramp", (1.1, 4.0), rate=(0.05, 1.0), start=(1.0, 2.0))
    assert ramp.at(0) == pytest.approx((1.05, 3.0)) and ramp.at(1) == pytest.approx((1.1, 4.0))
    assert ramp.at(9) == pytest.approx((1.1, 4.0))
    for bad in ([1, 2], [0, 1.1, 2.0], [1.5, 1.1, 2.0], [1, math.nan, 2.0]):
        with pytest.raises(ScheduleError):
            GoalSchedule.from_flat(bad)


def test_random_goal_schedules_hold_each_goal_one_to_three_steps_in_range():
    sch = random_schedule(200, (1, 3), (1.02, 1.25), (0.6, 1.4), seed=3)
    assert sch.mode == "schedule" and sch.length >= 200
    holds = [int(n) for n, _, _ in sch.segments]
    assert set(holds) == {1, 2, 3}  # every hold drawn, none other
    goals = [sch.at(k) for k in range(200)]
    assert all(1.02 <= h <= 1.25 and 0.6 <= v <= 1.4 for h, v in goals)
    changes = sum(a != b for a, b in zip(goals, goals[1:]))
    assert 200 / 3 - 1 <= changes <= 200 - 1
    assert random_schedule(200, (1, 3), (1.02, 1.25), (0.6, 1.4), seed=3) == sch
    assert random_schedule(200, (1, 3), (1.02, 1.25), (0.6, 1.4), seed=4) != sch
    for hold, heights in (((0, 3), (1.0, 1.2)), ((3, 1), (1.0, 1.2)), ((1, 3), (1.2, 1.0))):
        with pytest.raises(ScheduleError):
            random_schedule(10, hold, heights, (0.6, 1.4))
