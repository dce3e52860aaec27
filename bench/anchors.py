"""The first steps with nothing solved yet: continuation from the anchors.

A solver process that has just warmed up (at configure, or the reserve after
a swap) holds no recent solution: before the anchors (recent.ANCHORS, hold
steps across the envelope solved at warm-up) its first steps were cold
solves, 0.3-0.7 s here and up to 10 s beside two busy processes, past a step
of 0.7 s. Per wide start/goal pair (world.samples.wide_pairs: heights 1.0-1.3
l0, speeds 0.5-1.5 sqrt(g l0), a third of the pairs at the largest one-step
change; --seed), each a whole plan_raw call from the leg state the node plans
from, solved two ways:

    anchors  a planner holding only the anchors (the warm path: the
             continuation from the nearest, IPOPT warm starts, the cold path)
    cold     the cold path alone

Each plan is simulated on --offsets ground offsets in +-0.1. Prints the
anchors' warm-up time, then per way the plans solved, the median, 95th
percentile and largest call time, the share solved warm (from an anchor: a
Newton correction or the continuation) and by continuation, and the
largest apex error over all offsets.

    python bench/anchors.py [--pairs 40] [--seed 11] [--offsets 21]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.simulate import default_offsets, largest_apex_error
from aslip_planner_ros.core.solve.planner import Planner
from aslip_planner_ros.core.solve.recent import ANCHORS
from aslip_planner_ros.core.solve.solver import CONTINUED, PlanningError
from aslip_planner_ros.world.samples import wide_pairs


def timed(planner, start, goal, leg, library):
    t = time.perf_counter()
    try:
        plan, _ = planner.plan_raw(start, goal, library=library, leg=leg)
    except PlanningError as exc:
        return None, time.perf_counter() - t, exc.code
    return plan, time.perf_counter() - t, plan.solver.status


def summary(name, rows) -> str:
    t = sorted(r[0] for r in rows)
    solved = [r for r in rows if r[1] is not None]
    warm = sum(r[1].solver.warm_start for r in solved)
    continued = sum(r[2] == CONTINUED for r in rows)
    worst = max((r[3] for r in solved), default=float("nan"))
    return (
        f"{name:8} {len(solved):3d}/{len(rows):<3d} {1e3 * statistics.median(t):8.0f} "
        f"{1e3 * t[math.ceil(0.95 * len(t)) - 1]:6.0f} {1e3 * t[-1]:6.0f} "
        f"{warm:4d}/{len(rows):<4d} {continued:4d}/{len(rows):<4d} {worst:9.1e}"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=40)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--offsets", type=int, default=21)
    ns = ap.parse_args()
    offsets = default_offsets(ns.offsets)
    cfg = PlannerConfig()
    leg = (cfg.apex_hold_length, 0.0)
    print("building the solvers ...", file=sys.stderr, flush=True)
    built = Planner(cfg)
    built.prepare(cfg, leg_states=True, warm=True)  # the solvers, and anchors once
    anchored = Planner(cfg)
    anchored.solvers = built.solvers
    t = time.perf_counter()
    kept = anchored.anchor(cfg, leg)
    warm_up = time.perf_counter() - t
    cold = Planner(cfg)
    cold.solvers = built.solvers
    rows = {"anchors": [], "cold": []}
    for i, (start, goal) in enumerate(wide_pairs(ns.pairs, ns.seed)):
        line = f"{i:3d} ({start[0]:.3f}, {start[1]:.3f}) -> ({goal[0]:.3f}, {goal[1]:.3f})"
        for name, planner, library in (
            ("anchors", anchored, anchored.recent.anchored()),
            ("cold", cold, None),
        ):
            plan, dt, status = timed(planner, start, goal, leg, library)
            err = largest_apex_error(plan, offsets) if plan else float("nan")
            rows[name].append((dt, plan, status, err))
            how = "warm" if plan is not None and plan.solver.warm_start else "cold"
            line += f"  {name} {1e3 * dt:5.0f} ms {how} {status:<20} err {err:.1e}"
        print(line, file=sys.stderr, flush=True)
    print(
        f"anchors: {kept}/{len(ANCHORS)} solved at warm-up in {warm_up:.2f} s "
        f"(the solvers built before)"
    )
    print(
        f"{'way':8} {'solved':>7} {'median':>8} {'p95':>6} {'max':>6} {'warm':>9} {'continued':>9} "
        f"{'max err':>9}   (ms; first steps with nothing recent; apex errors: largest "
        f"over {ns.offsets} ground offsets in +-0.1, l0 / sqrt(g l0))"
    )
    for name, r in rows.items():
        print(summary(name, r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
