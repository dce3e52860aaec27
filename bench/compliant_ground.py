"""Plans on compliant ground and from a wrong apex estimate: minimum effort,
height-robust (the paper's cases) and the combined case sets (core.cases).

Plans for the steady gait and --pairs pairs of the wide sample, each method
solved --repeats times per pair (cold; the NLPs are built before timing);
per method: pairs solved, median time of the whole plan_step call (seeds,
retries and any staged solve included) and its ratio to the
height-robust plan's (median over pairs of the per-pair ratio of medians,
measured in this run). Then each plan simulated over ground offsets
{-0.1, -0.05, 0, 0.05, 0.1} x ground stiffnesses (core.model.Ground, in series
with the leg, damping --damping): runs that reached their apex, median and
largest apex error (max of height and speed, l0 and sqrt(g l0)).

Table 3: the same plans on rigid ground from a start apex whose speed is off
by START_SPEED_ERRORS (a height error is a ground offset: test_ground.py).

    python bench/compliant_ground.py [--pairs 3] [--repeats 3] [--damping 1.0]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from aslip_planner_ros.core.cases import case_set
from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.model import Ground
from aslip_planner_ros.core.simulate import simulate
from aslip_planner_ros.core.solve.solver import PlanningError, plan_step
from aslip_planner_ros.world.samples import wide_pairs

OFFSETS = (-0.1, -0.05, 0.0, 0.05, 0.1)
STIFFNESSES = (math.inf, 1000.0, 200.0, 100.0, 40.0)  # the leg's is 20
START_SPEED_ERRORS = (-0.02, -0.01, 0.01, 0.02)  # [sqrt(g l0)]


def row(method, label, runs):
    err = [max(abs(r.apex_height_error), abs(r.apex_speed_error)) for r in runs if r.success]
    print(
        f"{method:<17} {label:>9} {len(err):>3}/{len(runs):<4} "
        f"{np.median(err) if err else math.nan:11.2e} {max(err, default=math.nan):9.2e}",
        flush=True,
    )


def configs() -> dict:
    base = PlannerConfig()
    out = {"min_effort": base.with_(method="min_effort"), "height": base}
    for name in ("height+impedance", "all"):
        out[name] = base.with_(disturbances=case_set(name, base.model))
    return out


def timed_plans(cfgs: dict, pairs, repeats: int) -> tuple:
    """(plans, times): per method the last plan of each pair (None if it did
    not solve) and the median solve time of each pair."""
    for cfg in cfgs.values():  # build every NLP and solver before timing
        try:
            plan_step(cfg, (1.1, 1.0), (1.1, 1.0))
        except PlanningError:
            pass
    plans = {m: [] for m in cfgs}
    times = {m: [] for m in cfgs}
    for start, goal in pairs:
        for method, cfg in cfgs.items():
            got, t = None, []
            for _ in range(repeats):
                try:
                    t0 = time.perf_counter()
                    got = plan_step(cfg, start, goal)
                    t.append(time.perf_counter() - t0)
                except PlanningError as exc:
                    print(f"  {method} {start} -> {goal}: {exc.code}", flush=True)
                    got = None
                    break
            plans[method].append(got)
            times[method].append(float(np.median(t)) if got else math.nan)
    return plans, times


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--damping", type=float, default=1.0)
    ns = ap.parse_args()
    pairs = [((1.1, 1.0), (1.1, 1.0)), *wide_pairs(ns.pairs, seed=1)]
    cfgs = configs()
    print(f"{len(pairs)} start/goal pairs, {ns.repeats} solves each; cases per method:")
    for m, cfg in cfgs.items():
        print(f"  {m}: {len(cfg.cases)}")
    plans, times = timed_plans(cfgs, pairs, ns.repeats)
    print(f"\n{'method':<17} {'solved':>7} {'median s':>9} {'x height':>9}")
    for m in cfgs:
        t = np.array(times[m])
        ratio = np.nanmedian(t / np.array(times["height"]))
        solved = int(np.sum(np.isfinite(t)))
        print(f"{m:<17} {solved:>3}/{len(pairs):<3} {np.nanmedian(t):9.3f} {ratio:9.2f}")
    print(f"\n{len(OFFSETS)} offsets per ground, damping {ns.damping}")
    print(f"{'method':<17} {'stiffness':>9} {'reached':>8} {'median err':>11} {'max err':>9}")
    for method, ps in plans.items():
        ps = [p for p in ps if p is not None]
        for k in STIFFNESSES:
            ground = Ground() if math.isinf(k) else Ground(k, ns.damping)
            runs = [simulate(p, d, ground=ground) for p in ps for d in OFFSETS]
            row(method, f"{k:g}", runs)
    print(f"\n{'method':<17} {'speed err':>9} {'reached':>8} {'median err':>11} {'max err':>9}")
    for method, ps in plans.items():
        ps = [p for p in ps if p is not None]
        for dv in START_SPEED_ERRORS:
            runs = [simulate(p, d, start_error=(0.0, dv)) for p in ps for d in OFFSETS]
            row(method, f"{dv:+g}", runs)


if __name__ == "__main__":
    main()
