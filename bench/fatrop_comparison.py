"""FATROP against IPOPT on the same robust NLP, from the same cold seed.

FATROP (bundled with CasADi 3.8) is an interior-point solver for stage-wise
optimal control problems: a Riccati recursion over the stages, which it reads
from the order of the variables and constraints ("structure_detection":
"auto"), so it applies only where the NLP is laid out stage by stage, each
stage's constraints reaching the next stage only. The robust NLP is laid out
case by case, and every node's set point depends on the shared control
points. This bench asks CasADi's FATROP interface for the structured solver
(and prints why it refuses, if it does), then times a few iterations of its
unstructured mode ("none": one stage) against IPOPT (the planner's cold
solver, and IPOPT with the exact Hessian) from the planner's first cold seed
of one wide pair (world.samples.wide_pairs, --seed).

    python bench/fatrop_comparison.py [--seed 5] [--cases 5] [--fatrop-iter 3]
"""

from __future__ import annotations

import argparse
import time

import casadi as ca

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.methods.robust import robust_seed
from aslip_planner_ros.core.nlp import ipopt
from aslip_planner_ros.core.simulate import default_offsets
from aslip_planner_ros.world.samples import wide_pairs


def timed(fn, problem, x0, params) -> tuple:
    """(seconds, iterations, status) of one solve."""
    t0 = time.perf_counter()
    fn(x0=x0, p=params, **problem.bounds)
    st = fn.stats()
    return time.perf_counter() - t0, int(st.get("iter_count", -1)), st.get("return_status", "")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=5, help="of the wide sample (its first pair)")
    ap.add_argument("--cases", type=int, default=5, help="evenly spaced ground offsets in +-0.1")
    ap.add_argument("--fatrop-iter", type=int, default=3, help="iterations of unstructured FATROP")
    ns = ap.parse_args()
    cfg = PlannerConfig(disturbances=tuple(d for d in default_offsets(ns.cases) if d != 0.0))
    problem = ipopt.problem_for(cfg)
    start, goal = wide_pairs(1, seed=ns.seed)[0]
    x0, params = robust_seed(cfg, start, goal)
    print(
        f"robust NLP, {ns.cases} cases: {problem.nlp['x'].numel()} variables, "
        f"{problem.nlp['g'].numel()} constraints; pair {start} -> {goal}",
        flush=True,
    )
    equality = [bool(v) for v in problem.bounds["lbg"] == problem.bounds["ubg"]]
    quiet = {"print_time": False, "equality": equality}
    try:
        ca.nlpsol("fatrop_auto", "fatrop", problem.nlp, {**quiet, "structure_detection": "auto"})
        print("FATROP, structure detected: built")
    except RuntimeError as exc:
        why = next((line for line in str(exc).splitlines() if "Fatrop:" in line), str(exc))
        print(f"FATROP, structure detected: refused: {why[:140]}")
    rows = []
    raw = ipopt.solve(cfg, params, x0)
    st = raw.stats
    rows.append(("IPOPT, the planner's cold solve", st.wall_time, st.iterations, st.status))
    exact = ca.nlpsol(
        "ipopt_exact",
        "ipopt",
        problem.nlp,
        {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": cfg.tol},
    )
    rows.append(("IPOPT, exact Hessian, its own convergence", *timed(exact, problem, x0, params)))
    dense = ca.nlpsol(
        "fatrop_none",
        "fatrop",
        problem.nlp,
        {
            **quiet,
            "structure_detection": "none",
            "fatrop": {"print_level": 0, "max_iter": ns.fatrop_iter},
        },
    )
    rows.append(
        (f"FATROP, one stage, {ns.fatrop_iter} iterations", *timed(dense, problem, x0, params))
    )
    print(f"\n{'solver':<44} {'time [s]':>9} {'iterations':>11} {'per iteration':>14}  status")
    for name, secs, its, status in rows:
        per = secs / max(its, 1)
        print(f"{name:<44} {secs:9.3f} {its:11d} {per * 1e3:11.1f} ms  {status}")
    per_iter = [secs / max(its, 1) for _, secs, its, _ in rows]
    print(f"FATROP one stage / IPOPT per iteration: {per_iter[2] / per_iter[0]:.0f}x")


if __name__ == "__main__":
    main()
