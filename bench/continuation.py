"""Steps far from every warm start: the continuation from recent solutions.

A robot whose goal changes at random runs, per goal, the step into it (from
its noisy apex estimate) and then that goal's hold step (start = goal). Both
are usually farther from the planner's latest solution than a warm start's
Newton correction reaches (recent.NEAR), and were solved cold. Per --goals
random goal changes (within the one-step bounds and the envelope's heights
1.02-1.25 and speeds 0.6-1.4 [l0, sqrt(g l0)], --seed), both steps are solved
two ways, each a whole plan_raw call from the leg state the node plans from:

    recent   warm from the planner's own recent solutions, as the node's
             solver process does (recent.RecentSolutions: chord steps, the
             Newton correction of the latest, the continuation from the
             nearest, IPOPT warm starts, the cold path)
    cold     the cold path alone, on a planner of its own

Each plan is simulated on --offsets ground offsets in +-0.1; the table prints
per step kind the median and largest call time, the share solved by
continuation, and the largest apex error over all offsets of each path.

    python bench/continuation.py [--goals 20] [--seed 3] [--offsets 11]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.simulate import default_offsets, largest_apex_error
from aslip_planner_ros.core.solve.planner import Planner
from aslip_planner_ros.core.solve.solver import CONTINUED, PlanningError

HEIGHTS, SPEEDS = (1.02, 1.25), (0.6, 1.4)
CHANGE = (0.15, 0.6)  # largest one-step change asked (sequence.StepBounds)
NOISE = (0.005, 0.01)  # apex estimate noise (std) of the step into a goal


def timed(planner, start, goal, leg, library):
    t = time.perf_counter()
    try:
        plan, raw = planner.plan_raw(start, goal, library=library, leg=leg)
    except PlanningError as exc:
        return None, None, time.perf_counter() - t, exc.code
    return plan, raw, time.perf_counter() - t, plan.solver.status


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goals", type=int, default=20)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--offsets", type=int, default=11)
    ns = ap.parse_args()
    rng = np.random.default_rng(ns.seed)
    offsets = default_offsets(ns.offsets)
    cfg = PlannerConfig()
    leg = (cfg.apex_hold_length, 0.0)
    warm, cold = Planner(cfg), Planner(cfg)
    goal = (1.1, 1.0)
    print("building the solvers ...", file=sys.stderr, flush=True)
    for planner in (warm, cold):
        plan, raw = planner.plan_raw(goal, goal, leg=leg)
    warm.recent.remember(raw, plan.start, plan.goal)
    warm.plan_raw((1.11, 1.01), goal, library=warm.recent, leg=leg)  # the corrector built
    rows = {"into": [], "hold": []}
    for i in range(ns.goals):
        new = tuple(
            float(np.clip(g + rng.uniform(-c, c), lo, hi))
            for g, c, (lo, hi) in zip(goal, CHANGE, (HEIGHTS, SPEEDS))
        )
        apex = tuple(g + rng.normal(0.0, s) for g, s in zip(goal, NOISE))
        for kind, start in (("into", apex), ("hold", new)):
            plan, raw, t_warm, status = timed(warm, start, new, leg, warm.recent)
            if raw is not None:
                warm.recent.remember(raw, plan.start, plan.goal)
            cplan, _, t_cold, _ = timed(cold, start, new, leg, None)
            e_warm = largest_apex_error(plan, offsets) if plan else float("nan")
            e_cold = largest_apex_error(cplan, offsets) if cplan else float("nan")
            rows[kind].append((t_warm, t_cold, status, e_warm, e_cold))
            print(
                f"{i:3d} {kind}  ({start[0]:.3f}, {start[1]:.3f}) -> ({new[0]:.3f}, "
                f"{new[1]:.3f})  recent {1e3 * t_warm:6.0f} ms {status:<20} err {e_warm:.1e}"
                f"  | cold {1e3 * t_cold:6.0f} ms err {e_cold:.1e}",
                file=sys.stderr,
                flush=True,
            )
        goal = new
    print(
        f"{'step':6} {'n':>3} {'recent med':>10} {'max':>6} {'continued':>9} "
        f"{'cold med':>8} {'max':>6} {'err recent':>10} {'err cold':>9}   (ms; "
        f"apex errors: largest over {ns.offsets} ground offsets in +-0.1, l0 / sqrt(g l0))"
    )
    for kind, r in rows.items():
        tw, tc = [x[0] for x in r], [x[1] for x in r]
        continued = sum(x[2] == CONTINUED for x in r)
        print(
            f"{kind:6} {len(r):3d} {1e3 * statistics.median(tw):10.0f} {1e3 * max(tw):6.0f} "
            f"{continued:4d}/{len(r):<4d} {1e3 * statistics.median(tc):8.0f} "
            f"{1e3 * max(tc):6.0f} {max(x[3] for x in r):10.1e} {max(x[4] for x in r):9.1e}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
