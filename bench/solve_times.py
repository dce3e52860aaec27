"""Solve-time benchmark: cold plans over the wide sample, and the cost of more cases.

Table 1 (default): the wide sample of `aslip_planner_ros.world.samples`
(--pairs pairs, --seed 0: apex heights 1.0-1.3 l0, speeds 0.5-1.5 sqrt(g l0),
one-step changes up to +-0.6 in speed and +-0.15 in height, a third of them at
the largest change). Each pair is planned cold --repeats times per method (a
pair's time is the median of its repeats; whole plan_step calls). Every robust
plan is then simulated on 21 ground offsets in [-0.1, 0.1] (core.sweep: the
five cases and between them; the largest apex error at each). Pairs whose
minimum-effort plan does not solve are listed apart; the slowest 5 robust
pairs are listed with their iterations, IPOPT status and Hessian. A --seed
other than 0 draws a sample of its own (one not tuned on).

Table 2 (--cases): the steady gait and --sweep-pairs pairs of the wide sample
(with a --seed other than 0: --pairs pairs of that seed's sample instead),
robust cold with 3, 5, 9 and 13 cases (9 and 13 also from the thinned
chain's plan, "thin": thinned_seed_above 5; evenly spaced ground offsets in
+-0.1; control points and goal tolerance automatic): NLP build time, solved,
median and largest call time, the median against 5 cases', iterations and
time per iteration (of the last IPOPT solve: from a thinned seed, the full
set's own, its seed's solve apart); with --simulate, every plan at 21 ground
offsets.

Times are medians on this machine; problem construction is paid before timing
(for a "thin" row, that of the thinned sets' NLPs too, by one step planned).

    python bench/solve_times.py [--pairs 48] [--repeats 3] [--seed 0]
    python bench/solve_times.py --cases [--sweep-pairs 3 | --seed 47 --pairs 40] [--simulate]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.methods.robust import THINNED_SEED_ABOVE
from aslip_planner_ros.core.nlp import ipopt
from aslip_planner_ros.core.simulate import default_offsets
from aslip_planner_ros.core.solve.solver import PlanningError, plan_step, prepare
from aslip_planner_ros.core.sweep import offset_sweep, summary, summary_lines
from aslip_planner_ros.world.samples import wide_pairs


def timed(cfg, start, goal):
    """(plan or None, error code, call time, the last solve's SolverStats)."""
    t0 = time.perf_counter()
    try:
        plan, code = plan_step(cfg, start, goal), ""
        stats = plan.solver
    except PlanningError as exc:
        plan, code, stats = None, exc.code, exc.stats
    return plan, code, time.perf_counter() - t0, stats


def solve_pair(cfg, start, goal, repeats):
    """(plan or None, error code, median call time over the repeats, stats)."""
    runs = [timed(cfg, start, goal) for _ in range(repeats)]
    plan, code, _, stats = runs[-1]
    return plan, code, float(np.median([r[2] for r in runs])), stats


def slowest(pairs, rows, n=5) -> list:
    """Lines on the n slowest pairs: time, iterations, IPOPT status, Hessian."""
    order = sorted(range(len(rows)), key=lambda i: rows[i][2], reverse=True)[:n]
    lines = []
    for i in order:
        (s, g), (plan, code, t, st) = pairs[i], rows[i]
        what = "solved" if plan is not None else code
        if st is None:
            lines.append(f"  {t:7.3f} s  {s} -> {g}: {what}")
            continue
        lines.append(
            f"  {t:7.3f} s  {s} -> {g}: {what}, {st.iterations} iterations, {st.status}, "
            f"{st.hessian or 'exact'} Hessian{', warm' if st.warm_start else ''}"
        )
    return lines


def pct(values, q):
    return float(np.percentile(values, q)) if len(values) else float("nan")


def table_wide(pairs, repeats):
    rows = {}
    for method in ("min_effort", "robust"):
        cfg = PlannerConfig(method=method)
        plan_step(cfg, (1.1, 1.0), (1.1, 1.0))  # build and cache the NLP
        rows[method] = [solve_pair(cfg, s, g, repeats) for s, g in pairs]
        done = sum(r[0] is not None for r in rows[method])
        print(f"  {method}: {done}/{len(pairs)} solved", flush=True)
    me_ok = [r[0] is not None for r in rows["min_effort"]]
    print(f"\n{len(pairs)} pairs x {repeats} repeats, whole plan_step calls, seconds")
    print(f"{'method':<11} {'solved':>9} {'median':>8} {'p95':>8} {'max':>8} {'iters med':>10}")
    for method, rs in rows.items():
        times = [r[2] for r, ok in zip(rs, me_ok) if r[0] is not None]
        iters = [r[0].solver.iterations for r in rs if r[0] is not None]
        solved = sum(r[0] is not None and ok for r, ok in zip(rs, me_ok))
        print(
            f"{method:<11} {solved:>4}/{sum(me_ok):<4} {np.median(times):8.3f} "
            f"{pct(times, 95):8.3f} {max(times):8.3f} {np.median(iters):10.0f}"
        )
    print("(robust solved counts pairs whose minimum-effort plan solves)")
    print("slowest robust pairs (the last solve's statistics):")
    print("\n".join(slowest(pairs, rows["robust"])))
    for (s, g), r, ok in zip(pairs, rows["robust"], me_ok):
        if r[0] is None:
            why = "min-effort fails too" if not ok else "min-effort solves"
            print(f"  robust failed: {s} -> {g}: {r[1]} after {r[2]:.2f} s ({why})")
    sweeps = [offset_sweep(plan) for plan, *_ in rows["robust"] if plan is not None]
    print("\n".join(summary_lines(summary(sweeps), "robust plans")))


def offsets(n_cases):
    """n_cases - 1 evenly spaced nonzero ground offsets in [-0.1, 0.1]."""
    return tuple(d for d in default_offsets(n_cases) if d != 0.0)


def table_cases(pairs, simulate=False):
    print(f"\nrobust cold over {len(pairs)} pairs, by number of cases")
    print(
        f"{'cases':>6} {'build [s]':>10} {'solved':>7} {'median [s]':>11} {'max [s]':>8} "
        f"{'x 5 cases':>10} {'iters med':>10} {'ms/iter':>8}"
    )
    base = None
    # 9 and 13 cases twice: from the nominal step (the default) and from the
    # thinned chain's plan (thinned_seed_above), the same NLP.
    rows = [(3, 0), (5, 0), (9, 0), (9, THINNED_SEED_ABOVE), (13, 0), (13, THINNED_SEED_ABOVE)]
    for n, above in rows:
        cfg = PlannerConfig(disturbances=offsets(n))
        cfg = cfg.with_(thinned_seed_above=above)
        t0 = time.perf_counter()
        ipopt.solver_for(cfg)
        if above:  # the thinned sets' NLPs too: one step planned (prepare)
            prepare(cfg)
        build = time.perf_counter() - t0
        runs = [timed(cfg, s, g) for s, g in pairs]
        ok = [(p, t) for p, _, t, _ in runs if p is not None]
        its = [p.solver.iterations for p, _ in ok]
        per_it = [1e3 * p.solver.wall_time / max(p.solver.iterations, 1) for p, _ in ok]
        med = np.median([t for _, t in ok]) if ok else float("nan")
        top = max((t for _, t in ok), default=float("nan"))
        base = med if n == 5 else base
        ratio = med / base if base else float("nan")
        label = f"{n} thin" if above else f"{n}"
        print(
            f"{label:>6} {build:10.2f} {len(ok):>3}/{len(pairs):<3} {med:11.3f} {top:8.2f} "
            f"{ratio:10.2f} {np.median(its) if its else float('nan'):10.0f} "
            f"{np.median(per_it) if per_it else float('nan'):8.1f}",
            flush=True,
        )
        if simulate:
            lines = summary_lines(summary([offset_sweep(p) for p, _ in ok]), "plans")
            print("\n".join("      " + line for line in lines))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=48)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0, help="of the wide sample (0: docs/results.md)")
    ap.add_argument("--cases", action="store_true", help="the case-count sweep instead")
    ap.add_argument("--sweep-pairs", type=int, default=3)
    ap.add_argument("--simulate", action="store_true", help="--cases: simulate every plan")
    ns = ap.parse_args()
    if ns.cases:
        sweep = [((1.1, 1.0), (1.1, 1.0)), *wide_pairs(ns.sweep_pairs, seed=3)]
        table_cases(wide_pairs(ns.pairs, seed=ns.seed) if ns.seed else sweep, ns.simulate)
        return
    print(f"wide sample: {ns.pairs} pairs, seed {ns.seed}", flush=True)
    table_wide(wide_pairs(ns.pairs, seed=ns.seed), ns.repeats)
    print("paper (MATLAB, mean): min_effort 0.90 s, robust 4.3 s")


if __name__ == "__main__":
    main()
