"""Policy plans (robust_feedback) against the open-loop robust plan of the same cases.

For each case set (the five ground-height cases plus soft ground at 2x or 10x
the leg's stiffness, both, or start-speed errors of +-0.02) and each pair
(the steady gait, then --pairs of the wide sample, seed --seed): the
open-loop robust plan and the policy plan (gain_terms --terms, twin goal
band --band, or the set's own), cold, each through plan_step; then every
plan simulated independently in every one of its cases (the simulation
applies the policy on the simulated leg), and on rigid ground at 21 offsets
over +-0.1. Per row: solved, whole-call time and its ratio to the
height-only robust plan of the same pair (solved in this run), the largest
apex error of the twin cases (soft ground, speed errors) as planned and as
simulated, the largest over the 21 offsets, falls, and the largest |r0''| of
the simulated stances against the limit. The first pair's times include
building each NLP.

    python bench/policy_plans.py [--pairs 2] [--seed 5] [--terms 4] [--sets 2x,10x,both,speed]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from aslip_planner_ros.core.cases import CaseSetOptions, case_set
from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.simulate import apex_error, simulate_case
from aslip_planner_ros.core.solve.solver import PlanningError, plan_step
from aslip_planner_ros.core.sweep import offset_sweep
from aslip_planner_ros.world.samples import wide_pairs

# name: (case set, its options, the twin band of the policy plan)
SETS = {
    "2x": ("height+impedance", CaseSetOptions(ground_stiffness_ratios=(2.0,)), 5e-3),
    "10x": ("height+impedance", CaseSetOptions(ground_stiffness_ratios=(10.0,)), 2e-2),
    "both": ("height+impedance", CaseSetOptions(), 2e-2),
    "speed": ("all", CaseSetOptions(ground_stiffness_ratios=()), 5e-3),
}


def timed(cfg, start, goal):
    t0 = time.perf_counter()
    try:
        plan = plan_step(cfg, start, goal)
    except PlanningError as exc:
        return None, time.perf_counter() - t0, exc.code
    return plan, time.perf_counter() - t0, ""


def twin_errors(plan) -> tuple:
    """(planned, simulated, largest |r0''|) over the cases that share a
    touchdown with an earlier one; the |r0''| over every case."""
    planned, simulated, peak = 0.0, 0.0, 0.0
    first = {}
    for tr, goal_err in zip(plan.cases, plan.goal_errors()):
        key = tr.case.touchdown_key()
        res = simulate_case(plan, tr.case)
        peak = max(peak, res.peak_setpoint_accel if res.success else math.inf)
        if key in first:  # shares the touchdown of an earlier case
            planned = max(planned, max(map(abs, goal_err)))
            simulated = max(simulated, apex_error(res))
        first.setdefault(key, tr)
    return planned, simulated, peak


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--terms", type=int, default=4)
    ap.add_argument("--band", type=float, default=0.0, help="twin goal band (0: the set's)")
    ap.add_argument("--sets", default=",".join(SETS))
    ns = ap.parse_args()
    pairs = [((1.1, 1.0), (1.1, 1.0))] + wide_pairs(ns.pairs, seed=ns.seed)
    base = PlannerConfig(max_wall_time=300.0)
    print(
        f"{'set':<6} {'method':<16} {'pair':<28} {'s':>7} {'x ht':>6} "
        f"{'twin plan':>9} {'twin sim':>9} {'21 offs':>9} {'|r0pp|':>6}",
        flush=True,
    )
    for start, goal in pairs:
        _, t_height, _ = timed(base, start, goal)
        for name in ns.sets.split(","):
            set_name, options, band = SETS[name]
            cases = case_set(set_name, base.model, options)
            for method in ("robust", "robust_feedback"):
                cfg = base.with_(method=method, disturbances=cases)
                if method == "robust_feedback":
                    cfg = cfg.with_(gain_terms=ns.terms, twin_goal_tolerance=ns.band or band)
                plan, took, code = timed(cfg, start, goal)
                pair = f"{start}->{goal}"
                if plan is None:
                    print(f"{name:<6} {method:<16} {pair:<28} {took:7.1f} {code}", flush=True)
                    continue
                planned, simulated, peak = twin_errors(plan)
                sweep = offset_sweep(plan)
                print(
                    f"{name:<6} {method:<16} {pair:<28} {took:7.1f} {took / t_height:6.1f} "
                    f"{planned:9.2e} {simulated:9.2e} {sweep.largest:9.2e} "
                    f"{peak:6.2f}",
                    flush=True,
                )
    print(f"(|r0''| limit {base.model.accel_max:g}; errors in l0 and sqrt(g l0))")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
