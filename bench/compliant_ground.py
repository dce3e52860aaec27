"""How today's plans fare on compliant ground and from a wrong apex estimate.

The baseline for ground-impedance and apex-error cases.

Plans for the steady gait and --pairs pairs of the wide sample (robust:
height cases only; minimum effort), each simulated over ground offsets
{-0.1, -0.05, 0, 0.05, 0.1} x ground stiffnesses (core.model.Ground, in series
with the leg, damping --damping). Per method and stiffness: runs that reached
their apex, median and largest apex error (max of height and speed, l0 and
sqrt(g l0)).

Table 2: the same plans on rigid ground from a start apex whose speed is off
by START_SPEED_ERRORS (a height error is a ground offset: test_ground.py).

    python bench/compliant_ground.py [--pairs 3] [--damping 1.0]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.model import Ground
from aslip_planner_ros.core.samples import wide_pairs
from aslip_planner_ros.core.simulate import simulate
from aslip_planner_ros.core.solver import PlanningError, plan_step

OFFSETS = (-0.1, -0.05, 0.0, 0.05, 0.1)
STIFFNESSES = (math.inf, 1000.0, 200.0, 100.0, 40.0)  # the leg's is 20
START_SPEED_ERRORS = (-0.03, -0.01, 0.01, 0.03)  # [sqrt(g l0)]


def row(method, label, runs):
    err = [max(abs(r.apex_height_error), abs(r.apex_speed_error)) for r in runs if r.success]
    print(
        f"{method:<11} {label:>9} {len(err):>3}/{len(runs):<4} "
        f"{np.median(err) if err else math.nan:11.2e} {max(err, default=math.nan):9.2e}",
        flush=True,
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--damping", type=float, default=1.0)
    ns = ap.parse_args()
    pairs = [((1.1, 1.0), (1.1, 1.0)), *wide_pairs(ns.pairs, seed=1)]
    print(
        f"{len(pairs)} start/goal pairs x {len(OFFSETS)} offsets per ground, damping {ns.damping}"
    )
    print(f"{'method':<11} {'stiffness':>9} {'reached':>8} {'median err':>11} {'max err':>9}")
    plans = {}
    for method in ("robust", "min_effort"):
        plans[method] = []
        for start, goal in pairs:
            try:
                plans[method].append(plan_step(PlannerConfig(method=method), start, goal))
            except PlanningError as exc:
                print(f"  {method} {start} -> {goal}: {exc.code}")
        for k in STIFFNESSES:
            ground = Ground() if math.isinf(k) else Ground(k, ns.damping)
            runs = [simulate(p, d, ground=ground) for p in plans[method] for d in OFFSETS]
            row(method, f"{k:g}", runs)
    print(f"\n{'method':<11} {'speed err':>9} {'reached':>8} {'median err':>11} {'max err':>9}")
    for method, ps in plans.items():
        for dv in START_SPEED_ERRORS:
            runs = [simulate(p, d, start_error=(0.0, dv)) for p in ps for d in OFFSETS]
            row(method, f"{dv:+g}", runs)


if __name__ == "__main__":
    main()
