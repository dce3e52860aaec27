"""Apex hold window: could every plan hold the same set point at the apex?

Today each plan brings its set point to rest after the last case's lift-off
where the plan itself has it (core.nlp.readout.apex_hold), so every plan
ends with a leg state of its own, and a solved step answers only a request
from that leg state. With one held value r* for every plan, any solved step
would start from the leg state every apex has. In ascending flight the set
point moves only the massless leg, so the body does not see where it goes;
what limits it is the window between the last case's lift-off and the first
case's apex (less the hold's margins) and the acceleration limit.

Per pair of the wide sample (--seed), from a free leg and from (0.9, 0):
the window [sqrt(l0/g)], today's held value, and for each r* the shortest
time (double integrator at --accel times the model's limit) from the plan's
set point at the window's start to rest at r*, as a fraction of the window
(below 1: it fits), and whether that path stays in the set-point range.

    python bench/apex_hold_window.py [--pairs 10] [--seed 31] [--targets 0.75 0.85 0.95]
        [--accel 1.0]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.nlp.readout import APEX_HOLD_MARGIN
from aslip_planner_ros.core.solve.solver import plan_step
from aslip_planner_ros.world.samples import wide_pairs


def rest_at(r0: float, v0: float, target: float, accel: float) -> tuple:
    """(shortest time, furthest set point on the way) from (r0, v0) to rest
    at target with |r0''| <= accel (bang-bang: one switch)."""
    stop = v0 * abs(v0) / (2.0 * accel)  # where braking at once comes to rest
    sign = 1.0 if target - r0 > stop else -1.0
    disc = 0.5 * v0 * v0 + sign * accel * (target - r0)
    t = (-sign * v0 + 2.0 * math.sqrt(max(disc, 0.0))) / accel
    # Moving away from the target first: it turns at r0 + stop.
    far = r0 + stop if v0 * (target - r0) < 0 else target
    return t, far


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--seed", type=int, default=31)
    ap.add_argument("--targets", type=float, nargs="+", default=[0.75, 0.85, 0.95])
    ap.add_argument("--accel", type=float, default=1.0, help="fraction of the model's limit")
    ns = ap.parse_args()
    config = PlannerConfig()
    m = config.model
    accel = ns.accel * m.accel_max
    rows = []
    for start, goal in wide_pairs(ns.pairs, seed=ns.seed):
        for leg in (None, (0.9, 0.0)):
            plan = plan_step(config, start, goal, leg=leg)
            t_from = max(c.t_liftoff for c in plan.cases) + APEX_HOLD_MARGIN
            t_rest = min(c.duration for c in plan.cases) - APEX_HOLD_MARGIN
            r, v, _ = plan.setpoint.evaluate(t_from)
            held = plan.setpoint.held_leg
            rows.append((start, goal, leg, t_rest - t_from, held, float(r), float(v)))
            print(
                f"{start} -> {goal} leg {leg or 'free'}: window {t_rest - t_from:.3f}, "
                f"held {held[0] if held else math.nan:.3f}, set point there "
                f"{float(r):.3f} at {float(v):+.3f}",
                flush=True,
            )
    windows = np.array([row[3] for row in rows])
    held = np.array([row[4][0] for row in rows if row[4] is not None])
    print(
        f"\nwindow min / median: {windows.min():.3f} / {np.median(windows):.3f} sqrt(l0/g); "
        f"today's held set point {held.min():.3f} - {held.max():.3f} l0 "
        f"({len(held)} of {len(rows)} plans held)"
    )
    print(f"{'r*':>6} {'fits':>7} {'in range':>9} {'time/window max':>16} {'median':>7}")
    for target in ns.targets:
        share, inside = [], 0
        for _, _, _, window, _, r0, v0 in rows:
            t, far = rest_at(r0, v0, target, accel)
            share.append(t / window if window > 0 else math.inf)
            inside += m.r0_min <= far <= m.r0_max
        share = np.array(share)
        print(
            f"{target:>6.3f} {int((share <= 1).sum()):>3}/{len(rows):<3} {inside:>4}/{len(rows):<4}"
            f" {share.max():>16.2f} {np.median(share):>7.2f}"
        )


if __name__ == "__main__":
    main()
