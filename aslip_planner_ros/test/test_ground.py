"""The testing simulation on compliant ground (a spring-damper in series with the leg)."""

import math

import numpy as np
import pytest

from aslip_planner_ros.core.model import Ground
from aslip_planner_ros.core.simulate import simulate

from .test_cli import one_line_error, run


def _error(res):
    return max(abs(res.apex_height_error), abs(res.apex_speed_error))


def test_rigid_ground_is_the_default_model_exactly(robust_plan):
    for offset in (-0.1, 0.0, 0.07):
        a, b = simulate(robust_plan, offset), simulate(robust_plan, offset, ground=Ground())
        assert (a.apex_height, a.apex_speed, a.t_liftoff) == (
            b.apex_height,
            b.apex_speed,
            b.t_liftoff,
        )


def test_stiff_ground_converges_to_rigid_ground(robust_plan):
    rigid = simulate(robust_plan, 0.0)
    gaps = []
    for k in (1e4, 1e5):
        res = simulate(robust_plan, 0.0, ground=Ground(k, 0.0))
        assert res.success
        gaps.append(
            abs(res.apex_height - rigid.apex_height) + abs(res.apex_speed - rigid.apex_speed)
        )
    assert gaps[1] < 5e-4
    assert 5 < gaps[0] / gaps[1] < 20  # first order in 1 / stiffness


def test_an_undamped_ground_balances_the_leg_at_every_instant(robust_plan):
    # Massless contact, no ground damping: k_g d = F (y + d) / r, so d never
    # goes negative (the ground only pushes) and peaks at no more than F / k_g.
    k = 200.0
    res = simulate(robust_plan, 0.0, ground=Ground(k, 0.0))
    assert res.success
    assert res.min_ground_deflection >= -1e-12
    assert 0.8 * res.peak_leg_force / k < res.max_ground_deflection <= res.peak_leg_force / k


def test_softer_ground_costs_a_height_robust_plan_more(robust_plan, min_effort_plan):
    for plan in (robust_plan, min_effort_plan):
        errors = [_error(simulate(plan, 0.0, ground=Ground(k, 1.0))) for k in (1e4, 200.0, 40.0)]
        assert errors[0] < errors[1] < errors[2]
        assert errors[2] > 1e-2  # ground 2x softer than the leg: far beyond the height cases


@pytest.mark.parametrize("bad", [Ground(-1.0), Ground(math.nan), Ground(100.0, -1.0)])
def test_bad_grounds_are_refused(robust_plan, bad):
    with pytest.raises(ValueError):
        simulate(robust_plan, 0.0, ground=bad)


def test_simulate_command_runs_a_grid_of_ground_stiffnesses(tmp_path, min_effort_plan):
    import json

    plan = tmp_path / "p.json"
    min_effort_plan.save(plan)
    out = tmp_path / "r.json"
    res = run(
        "simulate",
        str(plan),
        "--offsets",
        "0",
        "0.05",
        "--ground-stiffness",
        "inf",
        "100",
        "--ground-damping",
        "1",
        "--out",
        str(out),
    )
    assert res.returncode == 0, res.stderr
    records = json.loads(out.read_text())
    assert [(r["ground_stiffness"], r["offset"]) for r in records] == [
        (None, 0.0),
        (None, 0.05),
        (100.0, 0.0),
        (100.0, 0.05),
    ]
    assert np.all([r["success"] for r in records])
    one_line_error(run("simulate", str(plan), "--ground-stiffness", "-5"), 2)
    res = run(
        "simulate", str(plan), "--offsets", "0", "--start-error", "0", "0.02", "--out", str(out)
    )
    assert res.returncode == 0, res.stderr
    (rec,) = json.loads(out.read_text())
    assert rec["start_speed_error"] == 0.02 and rec["ground_stiffness"] is None


def test_on_an_undamped_ground_the_leg_force_builds_up_from_zero():
    # The massless contact carries nothing until the ground deflects: the
    # force starts at 0, which is a touchdown, not a leg that cannot push.
    from aslip_planner_ros.core.config import PlannerConfig
    from aslip_planner_ros.core.solve.solver import plan_step

    plan = plan_step(PlannerConfig(), (1.094, 0.923), (1.202, 0.909))
    for offset in (-0.05, 0.05, 0.1):
        res = simulate(plan, offset, ground=Ground(1000.0, 0.0))
        assert res.success, (offset, res.reason)
        assert 1e-3 < abs(res.apex_height_error) < 5e-2


def test_a_start_height_error_is_a_ground_offset(robust_plan):
    # Starting higher above the ground is the same step as ground that is lower
    # (integrated in shifted coordinates: equal to the integrator's accuracy).
    for dh in (-0.03, 0.02):
        a = simulate(robust_plan, 0.0, start_error=(dh, 0.0))
        b = simulate(robust_plan, -dh)
        assert a.success and b.success
        assert a.apex_height_error == pytest.approx(b.apex_height_error, abs=1e-7)
        assert a.apex_speed_error == pytest.approx(b.apex_speed_error, abs=1e-7)
        assert a.start_height_error == dh and a.record()["start_height_error"] == dh


def test_a_start_speed_error_is_beyond_the_height_cases(robust_plan):
    exact = simulate(robust_plan, 0.0, start_error=(0.0, 0.0))
    assert exact.apex_height == simulate(robust_plan, 0.0).apex_height
    errors = [_error(simulate(robust_plan, 0.0, start_error=(0.0, dv))) for dv in (0.01, 0.03)]
    assert 1e-3 < errors[0] < errors[1]  # grows with the speed error; no height case covers it
    with pytest.raises(ValueError):
        simulate(robust_plan, 0.0, start_error=(math.nan, 0.0))
