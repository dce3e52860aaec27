"""Solve-time benchmark: both planners over a fixed sample of start/goal pairs.

Sample: 24 pairs drawn (seed 0) from the study grid (heights 1.05-1.25,
speeds 0.8-1.2, 5 values per axis). Each pair is solved --repeats times per
method; a pair's time is the median of its repeats. Problem construction is
paid once before timing (the planner caches built problems).

    python bench/solve_times.py [--pairs 24] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.solver import PlanningError, plan_step
from aslip_planner_ros.experiment import DEFAULT_HEIGHTS, DEFAULT_SPEEDS


def sample_pairs(n, seed=0):
    rng = np.random.default_rng(seed)
    h, v = np.array(DEFAULT_HEIGHTS), np.array(DEFAULT_SPEEDS)
    return [
        ((float(rng.choice(h)), float(rng.choice(v))), (float(rng.choice(h)), float(rng.choice(v))))
        for _ in range(n)
    ]


def run(method, pairs, repeats):
    cfg = PlannerConfig(method=method)
    plan_step(cfg, (1.1, 1.0), (1.1, 1.0))  # build and cache the NLP
    solver_times, total_times, iters, solved = [], [], [], 0
    for start, goal in pairs:
        st, tt = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            try:
                plan = plan_step(cfg, start, goal)
            except PlanningError:
                break
            tt.append(time.perf_counter() - t0)
            st.append(plan.solver.wall_time)
        else:
            solved += 1
            solver_times.append(np.median(st))
            total_times.append(np.median(tt))
            iters.append(plan.solver.iterations)
    return solved, np.array(total_times), np.array(solver_times), np.array(iters)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=24)
    ap.add_argument("--repeats", type=int, default=3)
    ns = ap.parse_args()
    pairs = sample_pairs(ns.pairs)
    print(f"{len(pairs)} pairs x {ns.repeats} repeats; times in seconds")
    print(
        f"{'method':<11} {'solved':>7} {'median':>8} {'p95':>8} {'final NLP median':>17} "
        f"{'iters median':>13}"
    )
    medians = {}
    for method in ("min_effort", "robust"):
        solved, total, nlp, iters = run(method, pairs, ns.repeats)
        medians[method] = np.median(total)
        print(
            f"{method:<11} {solved:>3}/{len(pairs):<3} {np.median(total):8.3f} "
            f"{np.percentile(total, 95):8.3f} {np.median(nlp):17.3f} {np.median(iters):13.0f}"
        )
    print(f"robust / min_effort median ratio: {medians['robust'] / medians['min_effort']:.1f}")
    print("paper (MATLAB, mean): min_effort 0.90 s, robust 4.3 s")


if __name__ == "__main__":
    main()
