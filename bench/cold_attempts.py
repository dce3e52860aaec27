"""Cold robust attempt lists, side by side, and how each control span converges.

Table 1 (default): every pair of the wide sample (--seed, --pairs) planned
cold with the package's attempt list (robust.COLD_ATTEMPTS, "current") and
with the 0.13 list (four spans with caps of 40 iterations, "0.13"), the two
alternating per pair in one process (whole plan_step calls, seconds):
solved, median, 95th percentile, largest, and the current list against 0.13.
With --simulate every plan is simulated at the 11 design offsets.

Table 2 (--spans): each pair solved once per control span (span margins
1.1-1.5) and seed, capped at 60 iterations: the share of pairs that converge
within 15, 20 and 60 iterations, and the median iterations where it does.
This is what the attempt list is chosen from.

--cases N: N evenly spaced ground-offset cases in +-0.1 (sorted) instead of
the default set (0.1, 0.05, -0.05, -0.1: the same cases in another order,
which solves by other iteration paths).

    python bench/cold_attempts.py [--seed 67] [--pairs 40] [--cases N] [--simulate]
    python bench/cold_attempts.py --spans [--seed 41] [--pairs 40]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.methods import robust
from aslip_planner_ros.core.simulate import default_offsets, simulate_many
from aslip_planner_ros.core.solve.solver import PlanningError, plan_step
from aslip_planner_ros.world.samples import wide_pairs

# The nominal-seed list of 0.13 (seed, span margin, cap), for comparison.
ATTEMPTS_0_13 = (
    ("nominal", None, 40),
    ("nominal", 1.3, 40),
    ("nominal", 1.2, 40),
    ("nominal", 1.35, 40),
    ("cases", None, 40),
    ("cases", 1.5, 60),
    ("cases", 1.1, 60),
    ("cases", None, None),
)
SPAN_MARGINS = (1.1, 1.15, 1.2, 1.25, 1.3, 1.35, 1.4, 1.5)


def config_for(n_cases: int) -> PlannerConfig:
    if not n_cases:
        return PlannerConfig()
    return PlannerConfig(disturbances=tuple(d for d in default_offsets(n_cases) if d != 0.0))


def timed(cfg, start, goal, attempts, simulate):
    """(call time, solved, largest simulated apex error or None, simulation failures)."""
    current = robust.COLD_ATTEMPTS["nominal"]
    robust.COLD_ATTEMPTS["nominal"] = attempts
    try:
        t0 = time.perf_counter()
        plan = plan_step(cfg, start, goal)
        wall = time.perf_counter() - t0
    except PlanningError:
        return time.perf_counter() - t0, False, None, 0
    finally:
        robust.COLD_ATTEMPTS["nominal"] = current
    if not simulate:
        return wall, True, None, 0
    runs = simulate_many(plan)
    errors = [max(abs(r.apex_height_error), abs(r.apex_speed_error)) for r in runs if r.success]
    return wall, True, max(errors, default=None), sum(not r.success for r in runs)


def table_lists(pairs, cfg, simulate):
    lists = {"current": robust.COLD_ATTEMPTS["nominal"], "0.13": ATTEMPTS_0_13}
    rows = {name: [] for name in lists}
    plan_step(cfg, (1.1, 1.0), (1.1, 1.0))  # build and cache the NLP
    for i, (s, g) in enumerate(pairs):
        order = list(lists) if i % 2 == 0 else list(reversed(lists))
        for name in order:
            rows[name].append(timed(cfg, s, g, lists[name], simulate))
        if (i + 1) % 10 == 0:
            print(f"  {i + 1}/{len(pairs)} pairs", flush=True)
    print(f"\n{len(pairs)} pairs, whole plan_step calls, seconds")
    print(f"{'list':<8} {'solved':>7} {'median':>8} {'p95':>8} {'max':>8}  slowest 5")
    stats = {}
    for name, rs in rows.items():
        t = np.array([r[0] for r in rs])
        stats[name] = (np.median(t), np.percentile(t, 95), t.max())
        solved = sum(r[1] for r in rs)
        top = " ".join(f"{x:.2f}" for x in np.sort(t)[-5:])
        print(
            f"{name:<8} {solved:>3}/{len(rs):<3} {stats[name][0]:8.3f} {stats[name][1]:8.3f} "
            f"{stats[name][2]:8.2f}  {top}"
        )
        if simulate:
            errs = [r[2] for r in rs if r[2] is not None]
            fails = sum(r[3] for r in rs)
            print(f"         simulated: {fails} failures, largest apex error {max(errs):.2e}")
    ratio = [a / b for a, b in zip(stats["current"], stats["0.13"])]
    print("current / 0.13: median {:.2f}, p95 {:.2f}, max {:.2f}".format(*ratio))


def table_spans(pairs, cfg):
    plan_step(cfg, (1.1, 1.0), (1.1, 1.0))
    found = {(seed, m): [] for seed in ("nominal", "cases") for m in SPAN_MARGINS}
    for i, (s, g) in enumerate(pairs):
        for (seed, m), its in found.items():
            c = cfg.with_(robust_seed=seed, span_margin=m)
            raw = robust.solve_robust_cold(c, s, g, cap=60)
            its.append(raw.stats.iterations if raw.stats.success else None)
        if (i + 1) % 10 == 0:
            print(f"  {i + 1}/{len(pairs)} pairs", flush=True)
    print(f"\n{len(pairs)} pairs, one solve per span, capped at 60 iterations")
    print(f"{'seed':<8} {'span':>5} {'<=15':>6} {'<=20':>6} {'<=60':>6} {'iters med':>10}")
    for (seed, m), its in found.items():
        ok = [n for n in its if n is not None]
        share = [np.mean([n is not None and n <= k for n in its]) for k in (15, 20, 60)]
        med = np.median(ok) if ok else float("nan")
        print(f"{seed:<8} {m:5.2f} {share[0]:6.2f} {share[1]:6.2f} {share[2]:6.2f} {med:10.0f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=67, help="of the wide sample")
    ap.add_argument("--pairs", type=int, default=40)
    ap.add_argument(
        "--cases", type=int, default=0, help="N sorted height cases (0: the default set)"
    )
    ap.add_argument("--simulate", action="store_true")
    ap.add_argument("--spans", action="store_true", help="convergence by control span instead")
    ns = ap.parse_args()
    cfg = config_for(ns.cases)
    pairs = wide_pairs(ns.pairs, seed=ns.seed)
    print(f"wide sample: {ns.pairs} pairs, seed {ns.seed}, {len(cfg.cases)} cases", flush=True)
    if ns.spans:
        table_spans(pairs, cfg)
    else:
        table_lists(pairs, cfg, ns.simulate)


if __name__ == "__main__":
    main()
