"""Re-planning latency: warm starts from a gait library against cold solves.

Requests: --requests start/goal pairs of the wide envelope
(`world.samples.wide_pairs`, --seed, default 1, every one-step change drawn
uniformly up to +-0.6 in speed and +-0.15 in height), so almost never on a grid
point; pairs outside the library's range are skipped (the count is printed).
Each request is planned four ways, in alternation, in the same run: warm (the
planner's default: the Newton corrector from the nearest entries, then IPOPT),
warm by IPOPT alone (newton_warm_steps 0: L-BFGS attempt, then exact Hessian),
warm with the exact Hessian alone, and cold; the time is the whole plan_step
call (seeds, solve and plan read-out). Warm plans are then tested in
simulation on 11 ground offsets in [-0.1, 0.1].

    python bench/replan_latency.py LIBRARY.npz [--requests 200] [--seed 1] [--method robust]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.simulate import simulate_many
from aslip_planner_ros.core.solve.library import GaitLibrary
from aslip_planner_ros.core.solve.solver import PlanningError, plan_step, prepare
from aslip_planner_ros.world.samples import wide_pairs


def timed(cfg, start, goal, lib):
    t0 = time.perf_counter()
    try:
        plan = plan_step(cfg, start, goal, library=lib)
    except PlanningError:
        return None, time.perf_counter() - t0
    return plan, time.perf_counter() - t0


def row(name, times, solved, n):
    t = np.asarray(times)
    return (
        f"{name:<6} solved {solved:>3}/{n}  median {1e3 * np.median(t):7.1f} ms  "
        f"p95 {1e3 * np.percentile(t, 95):7.1f} ms  max {1e3 * t.max():7.1f} ms"
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("library")
    ap.add_argument("--requests", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1, help="seed of the wide sample")
    ap.add_argument("--method", default="robust", choices=("robust", "min_effort"))
    ap.add_argument("--no-sim", action="store_true", help="skip the simulation check")
    ap.add_argument(
        "--quasi-newton-iter",
        type=int,
        default=PlannerConfig().quasi_newton_warm_iter,
        help="L-BFGS iterations of the quick warm attempt (default: the planner's default)",
    )
    ns = ap.parse_args()
    lib = GaitLibrary.load(ns.library)
    # The library fixes the NLP; the solver settings are the planner's defaults.
    cfg = lib.config.with_(method=ns.method, quasi_newton_warm_iter=ns.quasi_newton_iter)
    lo, hi = lib.bounds
    pairs = [(*s, *g) for s, g in wide_pairs(ns.requests, seed=ns.seed, extreme=False)]
    pts = [p for p in pairs if np.all(np.asarray(p) >= lo) and np.all(np.asarray(p) <= hi)]
    print(f"{len(pts)} of {len(pairs)} requests inside the library's range")
    ns.requests = len(pts)
    by_ipopt = cfg.with_(newton_warm_steps=0)
    exact = by_ipopt.with_(quasi_newton_warm_iter=0)
    for c in (cfg, by_ipopt, exact):  # build every solver before timing
        prepare(c, lib)
    ways = {
        "warm": (cfg, lib),
        "ipopt": (by_ipopt, lib),
        "exact": (exact, lib),
        "cold": (cfg, None),
    }
    times = {k: [] for k in ways}
    solved = dict.fromkeys(ways, 0)
    fallbacks, quick, newton, plans = 0, 0, 0, []
    for p in pts:
        start, goal = (p[0], p[1]), (p[2], p[3])
        for name, (c, library) in ways.items():
            plan, t = timed(c, start, goal, library)
            times[name].append(t)
            if plan is None:
                continue
            solved[name] += 1
            if name == "warm":
                fallbacks += not plan.solver.warm_start
                quick += plan.solver.hessian == "lbfgs"
                newton += plan.solver.hessian == "none"
                plans.append(plan)
    print(
        f"{ns.requests} {ns.method} requests inside the library range "
        f"({len(lib)} grid points, {ns.library})"
    )
    print(
        row("warm", times["warm"], solved["warm"], ns.requests)
        + f"  (Newton corrector: {newton}, L-BFGS: {quick}, cold fallbacks: {fallbacks})"
    )
    print(row("ipopt", times["ipopt"], solved["ipopt"], ns.requests) + "  (IPOPT only)")
    print(row("exact", times["exact"], solved["exact"], ns.requests) + "  (exact Hessian only)")
    print(row("cold", times["cold"], solved["cold"], ns.requests))
    for name in ("warm", "ipopt", "exact"):
        ratio = np.median(times["cold"]) / np.median(times[name])
        print(f"median speed-up {name}/cold: {ratio:.1f}x")
    for name in ("ipopt", "exact"):
        ratio = np.median(times[name]) / np.median(times["warm"])
        p95 = np.percentile(times[name], 95) / np.percentile(times["warm"], 95)
        print(f"speed-up warm/{name}: median {ratio:.2f}x, p95 {p95:.2f}x")
    if not ns.no_sim:
        sims = [r for plan in plans for r in simulate_many(plan)]
        fails = sum(not r.success for r in sims)
        err = max(max(abs(r.apex_height_error), abs(r.apex_speed_error)) for r in sims if r.success)
        print(
            f"warm plans in simulation: {len(sims)} runs, {fails} failures, "
            f"largest apex error {err:.2e}"
        )


if __name__ == "__main__":
    main()
