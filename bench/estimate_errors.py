"""What an error in the apex estimate costs one robust step.

A plan starts from the apex as the robot estimates it; the robot runs it from
the true one. A height error is a ground offset (the body falls the same
height to the same ground), which the height cases already cover; a speed
error is not: at offset 0 a start-speed-error case touches down with the
nominal case (the same fall, the same time and leg angle) and meets the same
time-indexed set point, so one open-loop input cannot bring both to the goal
(problem._apex_conditions gives such a case a goal slack). This script plans
each pair of a wide sample (world.samples.wide_pairs, --seed) with the height
case set and with the height cases plus start-speed errors of +-0.02 (the
`all` set without its soft ground), runs each plan from starts off by the
given errors on --offsets ground offsets in +-0.09 (a height error moves the
offset the plan meets by that much: +-0.09 keeps it within the cases' +-0.1),
and prints, per case set
and error, the largest apex error over the pairs and offsets (height and
speed, leg units) and that error per unit of start error.

    python bench/estimate_errors.py [--pairs 12] [--seed 31] [--offsets 5]   # about 2 min
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from aslip_planner_ros.core.cases import CaseSpec, case_set
from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.simulate import default_offsets, simulate
from aslip_planner_ros.core.solve.solver import PlanningError, plan_step
from aslip_planner_ros.world.samples import wide_pairs

# Start errors (true minus estimate) [l0, sqrt(g l0)]: 1 cm and 0.02 sqrt(g l0)
# (6.3 cm/s) at l0 = 1 m, the larger estimate noise of bench/clocked_loop.py's
# robots, and twice that speed error.
ERRORS = ((0.01, 0.0), (-0.01, 0.0), (0.0, 0.02), (0.0, -0.02), (0.0, 0.04), (0.01, 0.02))
SPEED_CASES = (0.02, -0.02)


def case_sets(config: PlannerConfig) -> dict:
    height = case_set("height", config.model)
    speed = tuple(CaseSpec(speed_error=v) for v in SPEED_CASES)
    return {"height": height, "height+speed errors": (*height, *speed)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=12)
    ap.add_argument("--seed", type=int, default=31)
    ap.add_argument("--offsets", type=int, default=5)
    ns = ap.parse_args()
    base = PlannerConfig()
    pairs = wide_pairs(ns.pairs, seed=ns.seed)
    reach = 0.1 - max(abs(dh) for dh, _ in ERRORS)
    offsets = default_offsets(ns.offsets, limit=reach)
    print(f"{ns.pairs} wide pairs (seed {ns.seed}), {ns.offsets} ground offsets in +-{reach:g}")
    print(f"{'case set':<22} {'start error':>14} {'height e':>9} {'speed e':>9} {'per unit':>9}")
    for name, cases in case_sets(base).items():
        config = base.with_(disturbances=tuple(cases))
        t0, plans = time.perf_counter(), []
        for start, goal in pairs:
            try:
                plans.append(plan_step(config, start, goal))
            except PlanningError as exc:
                print(f"  {start} -> {goal}: {exc.code}")
        took = time.perf_counter() - t0
        for dh, dv in ERRORS:
            worst = np.zeros(2)
            for plan in plans:
                for offset in offsets:
                    res = simulate(plan, offset, start_error=(dh, dv))
                    if not res.success:
                        worst[:] = np.inf
                        continue
                    err = (res.apex_height - plan.goal[0], res.apex_speed - plan.goal[1])
                    worst = np.maximum(worst, np.abs(err))
            size = max(abs(dh), abs(dv))
            print(
                f"{name:<22} {f'{dh:+.2f}, {dv:+.2f}':>14} {worst[0]:>9.1e} {worst[1]:>9.1e} "
                f"{worst.max() / size:>9.2f}"
            )
        print(f"  ({len(plans)}/{len(pairs)} plans solved in {took:.1f} s)")


if __name__ == "__main__":
    main()
