"""The study on its --quick subset: records, resume after a kill, the report."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from aslip_planner_ros.studies.experiment import TIMING_FIELDS, read_records
from aslip_planner_ros.studies.report import build_report, error_ratios, method_stats

CLI = [sys.executable, "-m", "aslip_planner_ros.cli"]
pytestmark = pytest.mark.study


def _run(args, **kw):
    return subprocess.run(CLI + args, capture_output=True, text=True, timeout=600, **kw)


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("quick") / "results.jsonl"
    res = _run(["experiment", "--quick", "--out", str(out)])
    assert res.returncode == 0, res.stderr[-2000:]
    return out, read_records(out)


def _strip(records):
    keep = []
    for r in records:
        r = {k: v for k, v in r.items() if k not in TIMING_FIELDS}
        keep.append(r)
    return sorted(keep, key=lambda r: (r["pair"], r["method"]))


def test_quick_run_has_every_record_and_robust_never_fails(quick):
    _, records = quick
    assert len(records) == 32 and {(r["pair"], r["method"]) for r in records} == {
        (i, m) for i in range(16) for m in ("min_effort", "robust")
    }
    robust = [r for r in records if r["method"] == "robust"]
    assert all(r["solved"] for r in robust), [r.get("error") for r in robust]
    sims = [s for r in robust for s in r["sims"]]
    assert len(sims) == 16 * 11 and all(s["success"] for s in sims)
    # Between the cases too: 21 offsets, the 11 simulated ones reused as they are.
    for r in robust:
        sweep = r["sweep"]
        assert len(sweep["offsets"]) == 21 and None not in sweep["apex_errors"]
        ran = {s["offset"]: s for s in r["sims"]}
        for d, e in zip(sweep["offsets"], sweep["apex_errors"]):
            if d in ran:
                s = ran[d]
                assert e == max(abs(s["apex_height_error"]), abs(s["apex_speed_error"]))
        assert max(sweep["apex_errors"]) < 1e-3
    assert all("sweep" not in r for r in records if r["method"] == "min_effort")


def test_report_numbers_come_from_the_records(quick):
    _, records = quick
    me = [r for r in records if r["method"] == "min_effort" and r["solved"]]
    stats = method_stats(records, "min_effort")
    # By hand: mean solve time, and the share of failed simulations.
    assert stats["solve_mean"] == pytest.approx(np.mean([r["wall_time"] for r in me]))
    sims = [s for r in me for s in r["sims"]]
    assert stats["sim_fail"] == pytest.approx(sum(not s["success"] for s in sims) / len(sims))
    # Error ratio by hand for the runs where neither method failed.
    rob = {r["pair"]: r for r in records if r["method"] == "robust" and r["solved"]}
    hm, hr = [], []
    for r in me:
        for s_m, s_r in zip(r["sims"], rob[r["pair"]]["sims"]):
            if s_m["success"] and s_r["success"]:
                hm.append(abs(s_m["apex_height_error"]))
                hr.append(abs(s_r["apex_height_error"]))
    assert error_ratios(records)["height_ratio"] == pytest.approx(np.mean(hm) / np.mean(hr))
    md = build_report(records).markdown()
    assert "0.90" in md and "4.3" in md  # the paper's values stand beside ours
    sweep = method_stats(records, "robust")["sweep"]
    largest = max(max(r["sweep"]["apex_errors"]) for r in rob.values())
    assert sweep["plans"] == 16 and sweep["largest"] == largest
    assert f"largest apex error {largest:.2e}" in md


def test_report_command_writes_markdown_and_json(quick, tmp_path):
    path, _ = quick
    md, js = tmp_path / "r.md", tmp_path / "r.json"
    res = _run(["report", str(path), "--markdown", str(md), "--json", str(js)])
    assert res.returncode == 0, res.stderr
    data = json.loads(js.read_text())
    assert data["robust"]["plans"] == 16 and "| solve time mean [s] |" in md.read_text()


def test_killed_and_resumed_run_gives_the_same_records(quick, tmp_path):
    _, full = quick
    out = tmp_path / "results.jsonl"
    proc = subprocess.Popen(
        CLI + ["experiment", "--quick", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and len(read_records(out)) < 8:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = read_records(out)
    assert 8 <= len(partial) < 32
    res = _run(["experiment", "--quick", "--resume", "--out", str(out)])
    assert res.returncode == 0, res.stderr[-2000:]
    assert _strip(read_records(out)) == _strip(full)


def test_bad_grid_is_a_clear_error(tmp_path):
    res = _run(["experiment", "--start-heights", "1.1,abc", "--out", str(tmp_path / "x")])
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "comma-separated" in res.stderr
    res = _run(["experiment", "--methods", "robust,policy", "--out", str(tmp_path / "y")])
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "methods of the 'height' study are min_effort,robust" in res.stderr


@pytest.fixture(scope="module")
def impedance(tmp_path_factory):
    out = tmp_path_factory.mktemp("impedance") / "study.jsonl"
    args = ["experiment", "--quick", "--case-set", "height+impedance", "--limit", "4"]
    res = _run([*args, "--out", str(out)])
    assert res.returncode == 0, res.stderr[-2000:]
    return out, read_records(out)


def test_disturbance_study_records_and_report(impedance, tmp_path):
    """--case-set height+impedance on one pair: the four methods, each
    plan simulated over ground height x stiffness, and the report's table
    and maps from those records."""
    from aslip_planner_ros.studies import disturbance_study as study

    out, records = impedance
    assert sorted(r["method"] for r in records) == sorted(study.COMPARED)
    assert all(r["solved"] and r["case_set"] == "height+impedance" for r in records)
    grid = study.sim_grid("height+impedance")
    for r in records:
        assert len(r["sims"]) == len(grid) and r["effort"] >= 0 and r["peak_leg_force"] > 0
        seen = {(s["offset"], s["ground_stiffness"]) for s in r["sims"]}
        assert len(seen) == len(grid)
    stats = {m: study.method_stats(records, m, "height+impedance") for m in study.COMPARED}
    # What the combined cases buy, what the policy buys over them (this
    # pair: 0.05 -> 0.02 soft-ground median), and that the height cases still hold.
    assert stats["combined"]["err_median_soft"] < stats["robust"]["err_median_soft"]
    assert stats["policy"]["err_median_soft"] < stats["combined"]["err_median_soft"]
    for method in ("robust", "combined", "policy"):
        assert stats[method]["err_max_rigid"] < 1e-2 and stats[method]["sim_fail"] == 0, method
    rep = _run(["report", str(out), "--figures", str(tmp_path / "fig")])
    assert rep.returncode == 0, rep.stderr[-2000:]
    assert "combined robust" in rep.stdout and "Plan call time, combined over" in rep.stdout
    assert "policy (robust_feedback)" in rep.stdout and "Plan call time, policy over" in rep.stdout
    assert (tmp_path / "fig" / "disturbance_maps.png").stat().st_size > 10_000


def test_a_dask_cluster_of_two_workers_gives_the_local_records(quick, impedance, tmp_path):
    """The paper's study and the disturbance study on a local Dask cluster
    (two worker processes, what --scheduler reaches): the records of the
    local pool's runs, so the same results table (timings apart). (The
    disturbance study's first two tasks: its third, the combined plan, is
    the slow one and runs the same way.)"""
    distributed = pytest.importorskip("distributed")
    from aslip_planner_ros.studies import disturbance_study as study
    from aslip_planner_ros.studies.experiment import (
        QUICK_HEIGHTS,
        QUICK_SPEEDS,
        Grid,
        run_experiment,
    )

    grid = Grid(QUICK_HEIGHTS, QUICK_SPEEDS, QUICK_HEIGHTS, QUICK_SPEEDS)
    paper, disturbed = tmp_path / "paper.jsonl", tmp_path / "study.jsonl"
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address
        run_experiment(grid, paper, limit=8, scheduler=address)
        run_experiment(grid, disturbed, limit=2, case_set="height+impedance", scheduler=address)
    on_dask = read_records(paper)
    asked = {(r["pair"], r["method"]) for r in on_dask}
    assert len(on_dask) == 8 and len(asked) == 8
    local = [r for r in quick[1] if (r["pair"], r["method"]) in asked]
    assert _strip(on_dask) == _strip(local)
    on_dask = read_records(disturbed)
    asked = {(r["pair"], r["method"]) for r in on_dask}
    assert asked == {(0, "min_effort"), (0, "robust")}
    local = [r for r in impedance[1] if (r["pair"], r["method"]) in asked]
    assert _strip(on_dask) == _strip(local)
    for method in ("min_effort", "robust"):  # the table's columns, timings apart
        a, b = (study.method_stats(recs, method, "height+impedance") for recs in (on_dask, local))
        untimed = [k for k in a if "solve" not in k]
        np.testing.assert_equal([a[k] for k in untimed], [b[k] for k in untimed])  # NaN == NaN


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "x.jsonl"
    res = _run(["experiment", "--quick", "--scheduler", "tcp://127.0.0.1:9", "--out", str(out)])
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "no Dask scheduler at tcp://127.0.0.1:9" in res.stderr
