"""The `aslip` command line: results, exit statuses, and one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

CLI = [sys.executable, "-m", "aslip_planner_ros.cli"]


def run(*args):
    return subprocess.run(CLI + list(args), capture_output=True, text=True, timeout=300)


def plan_min_effort(start, goal, out, *extra):
    return run(
        "plan",
        "--method",
        "min_effort",
        "--start",
        *start,
        "--goal",
        *goal,
        "--out",
        str(out),
        *extra,
    )


def one_line_error(res, status):
    assert res.returncode == status, (res.returncode, res.stdout, res.stderr)
    assert "Traceback" not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("aslip: error:"), res.stderr
    return lines[0]


def test_plan_then_simulate(tmp_path):
    plan, results, png = tmp_path / "p.json", tmp_path / "r.json", tmp_path / "p.png"
    res = plan_min_effort(("1.1", "1.0"), ("1.15", "1.05"), plan, "--plot", str(png))
    assert res.returncode == 0, res.stderr
    assert png.stat().st_size > 10_000
    res = run("simulate", str(plan), "--offsets", "0", "0.05", "--out", str(results))
    assert res.returncode == 0, res.stderr
    records = json.loads(results.read_text())
    assert [r["offset"] for r in records] == [0.0, 0.05]
    assert set(records[0]) >= {
        "offset",
        "success",
        "reason",
        "apex_height_error",
        "apex_speed_error",
    }
    assert abs(records[0]["apex_height_error"]) < 1e-3


def test_simulate_cases_of_any_kind_by_name(tmp_path):
    """--case names a case by its kinds' parameters; each runs in its own
    world (simulate_case), and an unknown parameter is a one-line error."""
    plan, results = tmp_path / "p.json", tmp_path / "r.json"
    assert plan_min_effort(("1.1", "1.0"), ("1.15", "1.05"), plan).returncode == 0
    cases = ("offset=0", "offset=0.03,ground_stiffness=40,ground_damping=0.89", "speed_error=0.01")
    res = run(
        "simulate", str(plan), *(a for c in cases for a in ("--case", c)), "--out", str(results)
    )
    assert res.returncode == 0, res.stderr
    records = json.loads(results.read_text())
    assert [r["case"]["offset"] for r in records] == [0.0, 0.03, 0.0]
    assert records[1]["case"]["ground_stiffness"] == 40.0 and records[1]["offset"] == 0.03
    assert records[2]["start_speed_error"] == pytest.approx(0.01, abs=1e-12)
    assert abs(records[0]["apex_height_error"]) < 1e-3  # the nominal case: the plan's own
    assert "ground k 40" in res.stdout
    line = one_line_error(run("simulate", str(plan), "--case", "bogus=1"), 2)
    assert "bogus" in line and "offset" in line  # names the known parameters


@pytest.mark.parametrize(
    "args, word",
    [
        (("--start", "nan", "1.0", "--goal", "1.1", "1.0"), "non-finite"),
        (("--start", "0.3", "1.0", "--goal", "1.1", "1.0"), "too low"),
        (("--start", "1.1", "-2", "--goal", "1.1", "1.0"), "speed"),
        (("--start", "1.1", "1.0", "--goal", "1.1", "40"), "speed"),
        (("--start", "1.1", "1.0", "--goal", "1.1", "1.0", "--nodes", "1", "2", "3"), "nodes"),
    ],
)
def test_plan_rejects_bad_input(tmp_path, args, word):
    line = one_line_error(run("plan", "--out", str(tmp_path / "p.json"), *args), 2)
    assert word in line


def test_unknown_method_is_a_usage_error(tmp_path):
    res = run("plan", "--method", "fast", "--start", "1", "1", "--goal", "1", "1", "--out", "x")
    assert res.returncode == 2 and "invalid choice" in res.stderr and "Traceback" not in res.stderr


def test_unreachable_goal_reports_the_solver_status(tmp_path):
    res = plan_min_effort(("1.1", "1.0"), ("2.0", "3.0"), tmp_path / "p.json")
    line = one_line_error(res, 3)
    assert "INFEASIBLE" in line and "Infeasible_Problem_Detected" in line
    assert not (tmp_path / "p.json").exists()


@pytest.mark.parametrize(
    "content, word",
    [
        ("not json", "not JSON"),
        ("[1, 2]", "JSON object"),
        ('{"format_version": 1, "method": "robust"}', "malformed plan"),
        ('{"format_version": 99}', "format_version"),
    ],
)
def test_simulate_rejects_malformed_plan_files(tmp_path, content, word):
    path = tmp_path / "bad.json"
    path.write_text(content)
    assert word in one_line_error(run("simulate", str(path)), 2)


def test_simulate_missing_file(tmp_path):
    assert "cannot read" in one_line_error(run("simulate", str(tmp_path / "none.json")), 2)


def test_plan_with_gait_limits_prints_its_figures(tmp_path):
    out = tmp_path / "p.json"
    res = plan_min_effort(("1.1", "1.0"), ("1.1", "1.0"), out, "--min-leg-length", "0.65")
    assert res.returncode == 0, res.stderr
    assert "gait (worst case)" in res.stdout
    gait = json.loads(out.read_text())["gait"]["worst"]
    assert gait["min_leg_length"] >= 0.65 - 1e-6
    one_line_error(plan_min_effort(("1.1", "1.0"), ("1.1", "1.0"), out, "--min-leg-length", "2"), 2)


def test_plan_sequence_splits_a_far_goal(tmp_path):
    args = ["--start", "1.1", "0.6", "--goal", "1.1", "1.4", "--method", "min_effort"]
    res = run("plan-sequence", *args, "--out-dir", str(tmp_path))
    assert res.returncode == 0, res.stderr
    assert "at least 2 steps" in res.stdout and "11/11" in res.stdout
    first = json.loads((tmp_path / "step_00.json").read_text())
    second = json.loads((tmp_path / "step_01.json").read_text())
    assert first["steps_to_goal"] == 2 and first["goal"]["speed"] == pytest.approx(1.0)
    assert second["steps_to_goal"] == 1 and second["start_leg"] == "given"
    one_line_error(run("plan-sequence", *args, "--step-bounds", "0", "0.6"), 2)
