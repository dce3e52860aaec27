"""The seams a likely change goes through: plan methods as objects, the
planner that owns its solvers, the disturbance case in the simulation, the
step record, and the earlier names still accepted."""

import json
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import pytest

from aslip_planner_ros.core import disturbances, methods
from aslip_planner_ros.core.cases import NOMINAL, CaseSpec
from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.disturbances import DisturbanceKind, Param
from aslip_planner_ros.core.methods import METHOD_NAMES, METHODS, method_of
from aslip_planner_ros.core.methods.base import NLP_FIELD
from aslip_planner_ros.core.methods.robust import ProfileInput, Robust, RobustOptions
from aslip_planner_ros.core.nlp import ipopt
from aslip_planner_ros.core.options import config_from
from aslip_planner_ros.core.plan import Plan
from aslip_planner_ros.core.requests import StepRequest
from aslip_planner_ros.core.simulate import simulate, simulate_case
from aslip_planner_ros.core.solve.planner import Planner
from aslip_planner_ros.core.solve.solver import plan_step
from aslip_planner_ros.tools.step_record import StepRecord, read_steps

START, GOAL = (1.1, 1.0), (1.15, 1.2)


def test_each_method_is_one_object_the_config_resolves():
    assert METHOD_NAMES == ("robust", "min_effort", "robust_feedback") == tuple(METHODS)
    robust = PlannerConfig(disturbances=(0.1, -0.1))
    assert robust.plan_method is method_of("robust") and robust.plan_method.has_fallback
    assert robust.cases == (NOMINAL, CaseSpec(0.1), CaseSpec(-0.1))
    me = robust.with_(method="min_effort")
    assert me.plan_method.name == "min_effort" and me.cases == (NOMINAL,)
    assert not me.plan_method.has_fallback and not me.quick_warm_used
    with pytest.raises(ValueError, match="unknown method 'fast'"):
        PlannerConfig(method="fast").validate()


def test_a_method_holds_its_own_options_in_the_config():
    """The robust method's settings are its options (RobustOptions), held by
    the config and answered by name; they shape only its own NLP's key, and a
    config file written before (flat) reads the same."""
    cfg = PlannerConfig(control_points=30, linking="cubic")
    assert cfg.options == RobustOptions(control_points=30, linking="cubic")
    assert cfg.options_for("robust") is cfg.options and cfg.control_points == 30
    assert cfg.control_points_used == 30 and cfg.with_(control_points=0).control_points_used == 20
    assert cfg.with_(control_points=0, linking="linear") == PlannerConfig()  # defaults: none held
    assert PlannerConfig.from_dict(cfg.to_dict()) == cfg
    flat = {k: v for k, v in cfg.to_dict().items() if k != "method_options"}
    assert PlannerConfig.from_dict({**flat, "control_points": 30, "linking": "cubic"}) == cfg
    me = PlannerConfig(method="min_effort")
    assert me.with_(control_points=30).structure_key() == me.structure_key()  # not its option
    assert cfg.structure_key() != PlannerConfig().structure_key()
    with pytest.raises(TypeError, match="unknown setting 'control_point'"):
        PlannerConfig(control_point=30)
    with pytest.raises(ValueError, match="control_points"):
        PlannerConfig(control_points=2).validate()


@dataclass(frozen=True)
class SmoothOptions(RobustOptions):
    smoothness: float = field(default=1e-2, metadata=NLP_FIELD)  # cost weight


class SmoothInput(ProfileInput):
    def finish(self, b, config, nominal):
        # The squared changes of the shared control values, as a cost.
        b.cost += config.smoothness * ca.sumsqr(ca.diff(self.values))
        return super().finish(b, config, nominal)


class SmoothRobust(Robust):
    """A method the package does not have, registered by this test alone: the
    robust plan with a cost on how much its control values change."""

    name = "robust_smooth"
    options_type = SmoothOptions

    def nlp_input(self, builder, config, span):
        return SmoothInput(builder, config, span)


def _roughness(plan) -> float:
    t = np.linspace(0.0, plan.nominal.duration, 400)
    return float(np.sum(np.diff(plan.setpoint.evaluate(t)[2]) ** 2))


def test_a_method_registered_in_a_test_plans_through_the_solver_process_path():
    """A module-sized subclass and register(): its options ride in the config
    the node sends its solver process, which plans it by the job the node
    runs (process.child.solve), and the node's messages carry it. Nothing of
    the package changes. The plan is checked as every plan is: its cases in
    the independent simulation."""
    from aslip_planner_ros.core.model import Units
    from aslip_planner_ros.node import convert
    from aslip_planner_ros.process import child

    plain = plan_step(PlannerConfig(), START, GOAL)
    with methods.registered(SmoothRobust()):
        cfg = PlannerConfig(method="robust_smooth", smoothness=0.05)
        assert cfg.options == SmoothOptions(smoothness=0.05) and cfg.smoothness == 0.05
        assert cfg.with_(smoothness=0.1).structure_key() != cfg.structure_key()
        request = StepRequest(START, GOAL, budget_s=30.0)
        job = child.solve(child._ChildState(), cfg.to_dict(), request, fallback="min_effort")
        assert not job.failed, (job.code, job.reason)
        plan = Plan.from_dict(job.plan)
        assert plan.method == "robust_smooth" and plan.robust and not plan.fallback
        for d in (-0.1, -0.05, 0.0, 0.05, 0.1):  # its cases, met
            r = simulate(plan, d)
            assert r.success and max(abs(r.apex_height_error), abs(r.apex_speed_error)) < 1e-3
        assert _roughness(plan) < _roughness(plain)  # its cost took effect
        msg = convert.setpoint_message(plan, Units(), 0)
        assert len(msg.points) > 10 and msg.joint_names
        with pytest.raises(ValueError, match="name of its own"):
            methods.register(SmoothRobust())
    with pytest.raises(ValueError, match="unknown method 'robust_smooth'"):
        PlannerConfig(method="robust_smooth").validate()


def test_a_planner_owns_its_solvers_bounded_and_apart_from_the_shared_ones():
    shared_before = ipopt._SHARED.sizes()
    planner = Planner(PlannerConfig(method="min_effort"), max_problems=1, max_solvers=1)
    plan = planner.plan(START, GOAL)
    assert planner.sizes()["problems"] == 1 and planner.sizes()["solvers"] == 1
    # Another structure: the first NLP and its solver are dropped, not kept.
    other = planner.config.with_(nodes=(10, 20, 10))
    planner.plan(START, GOAL, config=other)
    assert planner.solvers.sizes() == (1, 1)
    assert planner.solvers.keeps(other) and not planner.solvers.keeps(planner.config)
    assert ipopt._SHARED.sizes() == shared_before  # nothing of the planner's leaked there
    # The same solve as the plain function's, on solvers of its own.
    again = plan_step(planner.config, START, GOAL)
    assert again.solver.iterations == plan.solver.iterations
    np.testing.assert_allclose(again.setpoint.evaluate(0.3)[0], plan.setpoint.evaluate(0.3)[0])
    planner.clear()
    assert planner.sizes() == {"problems": 0, "solvers": 0, "libraries": 0, "recent": 0}


def test_a_reserve_warm_up_builds_only_the_solvers_of_requests_with_a_leg_state():
    """prepare with leg_states builds both kinds of request's solvers, and
    without stateless (a reserve solver process's warm-up) only those of
    requests that give the start leg state."""
    cfg = PlannerConfig(method="min_effort")
    with_leg = cfg.with_(fixed_start_leg=True)
    full, reserve = Planner(cfg), Planner(cfg)
    full.prepare(leg_states=True, warm=True)
    reserve.prepare(leg_states=True, warm=True, stateless=False)
    assert full.solvers.keeps(cfg) and full.solvers.keeps(with_leg)
    assert reserve.solvers.keeps(with_leg) and not reserve.solvers.keeps(cfg)
    assert reserve.solvers.sizes()[1] < full.solvers.sizes()[1]


def test_a_case_enters_the_simulation_through_simulate_case():
    plan = plan_step(PlannerConfig(method="min_effort"), START, GOAL)
    spec = CaseSpec(offset=0.03, ground_stiffness=60.0, ground_damping=0.5, speed_error=0.01)
    got = simulate_case(plan, spec)
    want = simulate(plan, 0.03, ground=spec.ground, start_error=(0.0, 0.01))
    # The same world: simulate_case derives the start error from the kinds'
    # start hooks (the start in the case's own frame, then back), which may
    # round the last digit of it, and the step with it.
    got, want = got.record(), {**want.record(), "case": spec.to_dict()}  # it says what it ran
    assert got.keys() == want.keys()
    for key, value in want.items():
        if isinstance(value, float):
            assert got[key] == pytest.approx(value, rel=1e-12, abs=1e-12), key
        else:
            assert got[key] == value, key
    assert spec.start(START) == pytest.approx((START[0] - 0.03, START[1] + 0.01))


class SpeedScaleError(DisturbanceKind):
    """A kind the package does not have, registered by this test alone: the
    speed estimate off in proportion to the speed (a leg-odometry scale
    error), v_true = v (1 + speed_scale_error)."""

    name = "speed_scale"
    params = (Param("speed_scale_error", 0.0, "1", "relative start-speed error"),)

    def start(self, values, h, v):
        return h, v * (1.0 + values["speed_scale_error"])


def test_a_disturbance_kind_registered_in_a_test_is_optimised_and_simulated(tmp_path):
    """One module-sized class and register(): the NLP, the seeds, the plan
    file and the simulation take the new kind through its start hook, and no
    file of the package changes. Its cases start as fast as the estimate's
    drop, so they share the nominal case's touchdown and meet the goal as
    closely as the input allows: the independent simulation must show the
    goal error the plan predicts, smaller than the height-only plan's."""
    start, goal, scale = (1.1, 1.5), (1.15, 1.5), 0.02
    height_only = plan_step(PlannerConfig(), start, goal, leg=(0.75, 0.0))
    with disturbances.registered(SpeedScaleError()):
        cases = (CaseSpec(speed_scale_error=scale), CaseSpec(speed_scale_error=-scale))
        assert cases[0].start(start) == pytest.approx((start[0], start[1] * (1 + scale)))
        cfg = PlannerConfig(disturbances=(*PlannerConfig().disturbances, *cases))
        # The options the node's parameters and the command line give.
        named = ["speed_scale_error=0.02", "speed_scale_error=-0.02"]
        assert config_from({"cases": named}) == cfg
        assert "speed_scale_error" in cfg.structure_key()[-1][0]  # an NLP parameter
        plan = plan_step(cfg, start, goal, leg=(0.75, 0.0))
        assert plan.solver.success, plan.solver.status
        errors, worst, worst_height_only = plan.goal_errors(), 0.0, 0.0
        for i, spec in ((5, cases[0]), (6, cases[1])):
            traj, dv = plan.cases[i], start[1] * spec.speed_scale_error
            assert traj.case == spec and traj.vx[0] == pytest.approx(start[1] + dv)
            got = simulate_case(plan, spec)
            want = simulate(plan, 0.0, start_error=(0.0, dv))
            assert got.apex_speed == pytest.approx(want.apex_speed, abs=1e-9)
            assert abs(got.apex_height_error - errors[i][0]) < 2e-3
            assert abs(got.apex_speed_error - errors[i][1]) < 2e-3
            worst += max(abs(got.apex_height_error), abs(got.apex_speed_error))
            other = simulate_case(height_only, spec)
            worst_height_only += max(abs(other.apex_height_error), abs(other.apex_speed_error))
        # The height-only plan meets every constraint of this NLP but with
        # larger goal slacks, whose sum the solve minimises.
        assert worst < worst_height_only
        for d in (-0.1, -0.05, 0.05, 0.1):  # the height cases still met
            r = simulate(plan, d)
            assert r.success and max(abs(r.apex_height_error), abs(r.apex_speed_error)) < 1e-3
        plan.save(tmp_path / "plan.json")
        assert Plan.load(tmp_path / "plan.json").cases[5].case == cases[0]
        with pytest.raises(ValueError, match="clash"):
            disturbances.register(type("Again", (SpeedScaleError,), {"name": "again"})())
    # Without the kind: the plan (its input) still reads, its case is refused
    # by name, and the NLP has the kind's parameters no more.
    again = Plan.load(tmp_path / "plan.json")
    assert again.cases[1].case == CaseSpec(offset=0.1)
    with pytest.raises(ValueError, match="speed_scale_error"):
        _ = again.cases[5].case
    with pytest.raises(TypeError, match="speed_scale_error"):
        CaseSpec(speed_scale_error=0.01)
    assert "speed_scale_error" not in PlannerConfig().structure_key()[-1][0]


def test_the_step_record_round_trips_through_its_summary_file():
    rec = StepRecord(step=3, offset_m=0.01, latency_s=math.nan, goal_height_m=1.1, goal_speed_mps=2)
    rec.late, rec.plan_arrival_s, rec.plan_rest_until_s = False, 0.1, 0.2
    rec.success, rec.reason = True, "apex"
    text = json.dumps({"steps": [rec.to_dict()]}, allow_nan=False)  # valid JSON: no NaN
    (back,) = read_steps(json.loads(text))
    assert math.isnan(back.latency_s) and back.in_rest() and not back.fell
    back.latency_s = rec.latency_s = 0.0
    assert back == rec
    # A file of another version: fields this one does not know are left out.
    assert StepRecord.from_dict({**rec.to_dict(), "extra": 1}) == rec


def test_earlier_option_names_still_work():
    from aslip_planner_ros.cli import build_parser
    from aslip_planner_ros.cli.options import config_of

    ap = build_parser()
    base = ["plan", "--start", "1.1", "1", "--goal", "1.1", "1", "--out", "p.json"]
    new = config_of(ap.parse_args([*base, "--ground-offsets", "0.07", "-0.07"]))
    old = config_of(ap.parse_args([*base, "--disturbances", "0.07", "-0.07"]))
    assert new == old and new.disturbances == (CaseSpec(0.07), CaseSpec(-0.07))
    assert config_from({"disturbances": [0.07]}) == config_from({"ground_offsets": [0.07]})
    assert config_from({"disturbances": []}) == config_from({})  # an alias not set
    assert ap.parse_args(["experiment", "--disturbances", "all"]).case_set == "all"
    assert ap.parse_args(["closed-loop", "--disturbance", "0.03"]).bump == 0.03


def test_an_nlp_without_cost_stops_at_its_first_feasible_iterate():
    """The robust problem has no cost, so the solve ends at the first iterate
    that meets every constraint and bound within tol (FEASIBLE_STOP): checked
    here by evaluating the constraints again at the returned point, and by
    the simulation of its plan. A problem with a cost (minimum effort, the
    robust one with an effort weight) ends by IPOPT's own test."""
    import casadi as ca

    from aslip_planner_ros.core.methods.robust import robust_seed
    from aslip_planner_ros.core.simulate import simulate_many

    start, goal = (1.1, 0.8), (1.2, 1.3)
    cfg = PlannerConfig()
    assert not ipopt.problem_for(cfg).has_cost
    assert ipopt.problem_for(cfg.with_(method="min_effort")).has_cost
    assert ipopt.problem_for(cfg.with_(robust_effort_weight=0.01)).has_cost
    plan = plan_step(cfg, start, goal)
    assert plan.solver.status == ipopt.FEASIBLE_STOP and plan.solver.success
    assert all(r.success for r in simulate_many(plan))
    x0, params = robust_seed(cfg, start, goal)
    raw = ipopt.solve(cfg, params, x0)
    assert raw.stats.status == ipopt.FEASIBLE_STOP and raw.stats.success
    nlp, bnd = raw.problem.nlp, raw.problem.bounds
    g = np.asarray(ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])(raw.x, params)).ravel()
    assert np.all(g >= bnd["lbg"] - cfg.tol) and np.all(g <= bnd["ubg"] + cfg.tol)
    assert np.all(raw.x >= bnd["lbx"]) and np.all(raw.x <= bnd["ubx"])
    effort = plan_step(cfg.with_(method="min_effort"), start, goal)
    assert effort.solver.status == "Solve_Succeeded"


def test_robust_cold_seeds_and_the_iteration_cap():
    """Both robust seeds plan a wide pair that passes the simulation; a capped
    solve ends as NOT_CONVERGED (not as a TIMEOUT) after its cap, so the next
    attempt runs, and no span is tried twice with as short a cap; an unknown
    seed is refused."""
    from aslip_planner_ros.core.methods.robust import COLD_ATTEMPTS, _tried_already, robust_seed
    from aslip_planner_ros.core.requests import ErrorCode, failure_code
    from aslip_planner_ros.core.simulate import simulate_many

    start, goal = (1.1, 0.8), (1.2, 1.3)
    for seed in ("nominal", "cases"):
        plan = plan_step(PlannerConfig(robust_seed=seed), start, goal)
        results = simulate_many(plan)
        assert all(r.success for r in results), seed
        assert max(abs(r.apex_height_error) for r in results) < 1e-3, seed
    cfg = PlannerConfig()
    x0, params = robust_seed(cfg, start, goal)
    raw = ipopt.solve(cfg, params, x0, cap=3)
    assert raw.stats.status == "Maximum_Iterations_Exceeded" and raw.stats.iterations <= 3
    assert failure_code(raw.stats.status) == ErrorCode.NOT_CONVERGED
    assert COLD_ATTEMPTS["nominal"][-1][2] is None  # the last attempt is uncapped
    # A span margin that the list names too is not solved twice with a cap as
    # short; a longer cap on the same span still runs.
    tried = {}
    assert not _tried_already(tried, ("nominal", 1.35), 20)
    assert _tried_already(tried, ("nominal", 1.35), 20)
    assert not _tried_already(tried, ("nominal", 1.3), 20)
    assert not _tried_already(tried, ("nominal", 1.35), None)
    assert _tried_already(tried, ("nominal", 1.35), 40)
    with pytest.raises(ValueError, match="robust_seed"):
        PlannerConfig(robust_seed="random").validate()


def test_the_touchdown_spline_keeps_the_errors_between_the_cases_small():
    """Between the optimised offsets the touchdown angle is interpolated: the
    not-a-knot spline (default) keeps every apex error of this study pair
    below 1e-3 at 21 offsets in +-0.1 (pchip, the schedule of before, missed
    at -0.02 and -0.03), and the same plan with pchip or linear does worse."""
    import copy

    from aslip_planner_ros.core.plan import TouchdownSchedule

    plan = plan_step(PlannerConfig(), (1.1, 0.9), (1.05, 0.9))
    assert plan.touchdown.interpolation == "spline"

    def worst(p):
        results = [simulate(p, d) for d in np.linspace(-0.1, 0.1, 21)]
        assert all(r.success for r in results)
        return max(max(abs(r.apex_height_error), abs(r.apex_speed_error)) for r in results)

    spline = worst(plan)
    assert spline < 1e-3
    td = plan.touchdown
    for kind in ("pchip", "linear"):
        other = copy.copy(plan)
        other.touchdown = TouchdownSchedule(td.times, td.angles, kind)
        assert worst(other) > 2 * spline, kind
    with pytest.raises(ValueError, match="touchdown_interpolation"):
        PlannerConfig(touchdown_interpolation="cubic").validate()


def test_the_control_points_follow_the_cases_that_own_a_touchdown():
    """control_points 0 (the default): 4 per case of its own touchdown, at
    least 20, so the default cases keep the NLP (and libraries) of an explicit
    20; a number is taken as given."""
    from aslip_planner_ros.core.cases import case_set
    from aslip_planner_ros.core.model import ModelParams

    base = PlannerConfig()
    assert base.control_points == 0 and base.control_points_used == 20
    assert base.structure_key() == base.with_(control_points=20).structure_key()
    nine = base.with_(disturbances=(-0.1, -0.075, -0.05, -0.025, 0.025, 0.05, 0.075, 0.1))
    assert nine.control_points_used == 36
    assert nine.structure_key() != nine.with_(control_points=20).structure_key()
    assert nine.with_(control_points=24).control_points_used == 24
    problem = ipopt.problem_for(base.with_(control_points=12))
    assert problem.unpack(problem.zeros(), "ctrl_accel").shape == (12, 1)
    shared = base.with_(disturbances=case_set("all", ModelParams()))
    assert len(shared.cases) == 9 and shared.control_points_used == 20
    with pytest.raises(ValueError, match="control_points"):
        base.with_(control_points=2).validate()


def test_larger_case_sets_meet_the_goal_within_a_band():
    """case_goal_tolerance -1 (the default): exactly up to 5 cases of their
    own touchdown (the default set keeps its NLP), within CASE_GOAL_TOLERANCE
    beyond; in both apex height and speed, for every disturbance case and
    never the nominal one; a number is taken as given."""
    from aslip_planner_ros.core.config import AUTOMATIC, CASE_GOAL_TOLERANCE

    base = PlannerConfig()
    assert base.case_goal_tolerance == AUTOMATIC and base.case_goal_tolerance_used == 0.0
    assert base.structure_key() == base.with_(case_goal_tolerance=0.0).structure_key()
    nine = base.with_(disturbances=(-0.1, -0.075, -0.05, -0.025, 0.025, 0.05, 0.075, 0.1))
    assert nine.case_goal_tolerance_used == CASE_GOAL_TOLERANCE
    assert nine.structure_key() != nine.with_(case_goal_tolerance=0.0).structure_key()
    assert nine.with_(case_goal_tolerance=0.0).case_goal_tolerance_used == 0.0

    def banded_rows(config, tol):
        bnd = ipopt.problem_for(config).bounds
        return int(np.sum((bnd["lbg"] == -tol) & (bnd["ubg"] == tol)))

    # Two rows (height, speed) per disturbance case, none for the nominal one.
    assert banded_rows(base.with_(case_goal_tolerance=1e-3), 1e-3) == 2 * 4
    assert banded_rows(base, CASE_GOAL_TOLERANCE) == 0
    for bad in (-0.5, 0.02, math.nan):
        with pytest.raises(ValueError, match="case_goal_tolerance"):
            base.with_(case_goal_tolerance=bad).validate()
