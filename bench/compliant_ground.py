"""How today's plans fare on compliant ground (the baseline for ground-impedance cases).

Plans for the steady gait and --pairs pairs of the wide sample (robust:
height cases only; minimum effort), each simulated over ground offsets
{-0.1, -0.05, 0, 0.05, 0.1} x ground stiffnesses (core.model.Ground, in series
with the leg, damping --damping). Per method and stiffness: runs that reached
their apex, median and largest apex error (max of height and speed, l0 and
sqrt(g l0)).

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
    for method in ("robust", "min_effort"):
        plans = []
        for start, goal in pairs:
            try:
                plans.append(plan_step(PlannerConfig(method=method), start, goal))
            except PlanningError as exc:
                print(f"  {method} {start} -> {goal}: {exc.code}")
        for k in STIFFNESSES:
            ground = Ground() if math.isinf(k) else Ground(k, ns.damping)
            runs = [simulate(p, d, ground=ground) for p in plans for d in OFFSETS]
            err = [
                max(abs(r.apex_height_error), abs(r.apex_speed_error)) for r in runs if r.success
            ]
            print(
                f"{method:<11} {k:>9g} {len(err):>3}/{len(runs):<4} "
                f"{np.median(err) if err else math.nan:11.2e} {max(err, default=math.nan):9.2e}",
                flush=True,
            )


if __name__ == "__main__":
    main()
