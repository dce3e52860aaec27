"""Warm-started plans from a gait library: height-only against the combined case sets.

Builds (or reuses, in --workdir) one library per case set over the wide
envelope, --points-per-axis per axis, then plans --requests wide pairs
(seed 2) from each, --repeats times, timing the whole plan_step call (the NLPs
and solvers are built first, core.solver.prepare). Per case set: requests
answered by a warm start, median / 90th percentile / largest call time, the
median over requests of the per-request ratio to the height-only call
(measured in this run), median IPOPT iterations, and how often the quick
L-BFGS warm attempt (quasi_newton_warm_iter iterations from the nearest entry)
converges on its own.

    python bench/case_set_warm.py [--points-per-axis 3] [--requests 20] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from aslip_planner_ros.core.cases import case_set
from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.solve.library import GaitLibrary
from aslip_planner_ros.core.solve.solver import (
    WARM_LBFGS,
    PlanningError,
    plan_step,
    prepare,
    solve_warm,
)
from aslip_planner_ros.studies.library_build import axis, build_library, grid_points
from aslip_planner_ros.world.samples import WIDE, wide_pairs

CASE_SETS = ("height", "height+impedance")


def library_for(name: str, config: PlannerConfig, workdir: Path, per_axis: int) -> GaitLibrary:
    path = workdir / f"{name.replace('+', '_')}_{per_axis}.npz"
    if not path.exists():
        heights, speeds = axis(WIDE.height, per_axis), axis(WIDE.speed, per_axis)
        points = grid_points(heights, speeds, WIDE.max_dheight, WIDE.max_dspeed)
        print(f"building the {name} library ({len(points)} points) in {path}", flush=True)
        build_library(path, points, config)
    return GaitLibrary.load(path)


def timed_calls(config, library, pairs, repeats: int) -> tuple:
    """(median call time per pair (NaN: no plan), warm-served count, iterations)."""
    times, warm, iters = [], 0, []
    for start, goal in pairs:
        t = []
        try:
            for _ in range(repeats):
                t0 = time.perf_counter()
                plan = plan_step(config, start, goal, library=library)
                t.append(time.perf_counter() - t0)
        except PlanningError as exc:
            print(f"  {start} -> {goal}: {exc.code}", flush=True)
            times.append(np.nan)
            continue
        times.append(float(np.median(t)))
        warm += bool(plan.solver.warm_start)
        iters.append(plan.solver.iterations)
    return np.array(times), warm, iters


def quick_attempts(config, library, pairs) -> int:
    """How many quick L-BFGS warm attempts converge on their own."""
    ok = 0
    for start, goal in pairs:
        entry = library.nearest("robust", start, goal, k=1)[0]
        ok += solve_warm(config, start, goal, entry, mode=WARM_LBFGS).stats.success
    return ok


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points-per-axis", type=int, default=3)
    ap.add_argument("--requests", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workdir", default="/tmp/aslip_case_set_warm")
    ns = ap.parse_args()
    workdir = Path(ns.workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    base = PlannerConfig()
    configs = {n: base.with_(disturbances=case_set(n, base.model)) for n in CASE_SETS}
    libraries = {n: library_for(n, c, workdir, ns.points_per_axis) for n, c in configs.items()}
    pairs = wide_pairs(ns.requests, seed=2)
    results = {}
    for name, cfg in configs.items():
        prepare(cfg, libraries[name])
        results[name] = timed_calls(cfg, libraries[name], pairs, ns.repeats)
    height = results["height"][0]
    per_axis = ns.points_per_axis
    print(f"\n{len(pairs)} wide requests, {ns.repeats} calls each, library {per_axis}/axis")
    print(
        f"{'case set':<17} {'warm':>6} {'median s':>9} {'p90 s':>7} {'max s':>7} "
        f"{'x height':>9} {'iters':>6} {'quick L-BFGS':>13}"
    )
    for name, (t, warm, iters) in results.items():
        quick = quick_attempts(configs[name], libraries[name], pairs)
        print(
            f"{name:<17} {warm:>3}/{len(pairs):<2} {np.nanmedian(t):9.3f} "
            f"{np.nanpercentile(t, 90):7.3f} {np.nanmax(t):7.3f} "
            f"{np.nanmedian(t / height):9.2f} {np.median(iters):6.0f} {quick:>9}/{len(pairs)}",
            flush=True,
        )


if __name__ == "__main__":
    main()
