"""Feedback phase: a prepared step answering a noisy apex estimate.

A step prepared a step ahead is solved for the predicted apex; the robot's
estimate of that apex is off by its noise. Per pair of the wide sample
(--seed, not the sample the chord settings were chosen on) the step is solved
and kept as the node's solver process keeps a prepared one (Planner.factorise:
its KKT matrix factorised there); then --requests requests per noise level
(apex height and speed errors, normal with the stds given) are answered three
ways, each a whole plan_raw call:

    chord    the default path: chord steps with the prepared matrix first
             (config.chord_steps), Newton steps and IPOPT after them
    newton   the path before it (chord_steps 0): Newton steps from the
             prepared solution, IPOPT after them
    replan   a full cold re-plan from the request's apex

Every plan is simulated on --offsets ground offsets in +-0.1; the table
prints the share each path solved, its call time (median / p95 / max, ms),
the share answered by chord steps alone, and the largest apex error of each
path over all offsets and requests (a path only counts where it solved).

    python bench/feedback_phase.py [--pairs 10] [--requests 5] [--seed 5]
        [--noise 0.005,0.01 0.01,0.02] [--offsets 21]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.simulate import default_offsets, largest_apex_error
from aslip_planner_ros.core.solve.planner import Planner
from aslip_planner_ros.core.solve.recent import RecentSolutions
from aslip_planner_ros.core.solve.solver import CHORD_SOLVED, PlanningError
from aslip_planner_ros.world.samples import wide_pairs

PATHS = ("chord", "newton", "replan")


def answer(planner, path, cfg, start, goal):
    """(plan or None, status, whole-call seconds) of one path."""
    t0 = time.perf_counter()
    try:
        if path == "replan":
            plan, raw = planner.plan_raw(start, goal, config=cfg, library=None)
        else:
            use = cfg if path == "chord" else cfg.with_(chord_steps=0)
            plan, raw = planner.plan_raw(start, goal, config=use, library=planner.recent)
    except PlanningError as exc:
        return None, exc.code, time.perf_counter() - t0
    return plan, raw.stats.status, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--requests", type=int, default=5)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--noise", nargs="+", default=["0.005,0.01", "0.01,0.02"])
    ap.add_argument("--offsets", type=int, default=21)
    args = ap.parse_args()
    levels = [tuple(float(v) for v in n.split(",")) for n in args.noise]
    offsets = default_offsets(args.offsets)
    cfg = PlannerConfig()
    pairs = wide_pairs(args.pairs, seed=args.seed, extreme=False)
    rng = np.random.default_rng(args.seed)
    rows = {lv: {p: [] for p in PATHS} for lv in levels}  # (solved, seconds, error, status)
    planner = Planner(cfg)
    planner.prepare(cfg, warm=True)  # every solver a path may use, built before timing
    for i, (start, goal) in enumerate(pairs):
        planner.recent = RecentSolutions()  # the pair's prepared step only
        try:
            plan, raw = planner.plan_raw(start, goal)
        except PlanningError as exc:
            why = f"pair {i}: {start} -> {goal}: prepared step failed ({exc.code})"
            print(why, file=sys.stderr)
            continue
        planner.recent.remember(raw, plan.start, plan.goal)
        planner.factorise(raw, plan.start, plan.goal)
        for lv in levels:
            for _ in range(args.requests):
                s = (start[0] + rng.normal(0, lv[0]), start[1] + rng.normal(0, lv[1]))
                for path in PATHS:
                    got, status, secs = answer(planner, path, cfg, s, goal)
                    err = largest_apex_error(got, offsets) if got is not None else float("nan")
                    rows[lv][path].append((got is not None, secs, err, status))
        print(f"pair {i + 1}/{len(pairs)}: {start} -> {goal} done", file=sys.stderr, flush=True)
    print(
        f"{len(pairs)} pairs (wide sample, seed {args.seed}), {args.requests} requests per noise "
        f"level, apex errors over {args.offsets} ground offsets in +-0.1"
    )
    print(
        f"{'noise (h, v)':>14} {'path':>7} {'solved':>7} {'by chord':>8} "
        f"{'med ms':>7} {'p95 ms':>7} {'max ms':>7} {'worst err':>10}"
    )
    for lv in levels:
        for path in PATHS:
            r = rows[lv][path]
            if not r:
                continue
            solved = [x for x in r if x[0]]
            secs = 1e3 * np.array([x[1] for x in r])
            errs = [x[2] for x in solved]
            chord = sum(x[3] == CHORD_SOLVED for x in r)
            print(
                f"{lv[0]:>6.3f},{lv[1]:<7.3f} {path:>7} {len(solved):>3}/{len(r):<3} "
                f"{chord:>4}/{len(r):<3} {np.median(secs):7.1f} {np.percentile(secs, 95):7.1f} "
                f"{secs.max():7.1f} {max(errs, default=float('nan')):10.2e}"
            )


if __name__ == "__main__":
    main()
