"""Closed loop on mixed ground (steps, ramps and soft patches): the
height-robust planner (the paper's cases) against the combined case set.

Three processes over loopback DDS per planner (studies/mixed_ground.py): terrain
"mixed" (4 cm steps, 4 m treads, 3 % ramps), bumps +-1 cm, true ground
stiffness cycled per step (rigid, 200, rigid, 40, rigid, rigid, 100 m g/l0;
the leg's is 20), damping the leg's. Prints falls, planning failures and the
apex errors (larger of height [m] and speed [m/s], l0 = 1 m) on soft and on
rigid steps, and the median solve time. --policy adds a third planner: the
policy plan (method robust_feedback) on the same case set.

    python bench/mixed_ground.py [--steps 200] [--case-set height+impedance] [--policy]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from aslip_planner_ros.studies import mixed_ground


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--case-set", default="height+impedance")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", help="folder for the runs (default: a temporary one)")
    ap.add_argument("--policy", action="store_true", help="and the policy plan on the case set")
    ap.add_argument("--only-policy", action="store_true", help="the policy plan alone")
    ns = ap.parse_args()
    out = Path(ns.out or tempfile.mkdtemp(prefix="mixed_ground_"))
    print(f"{ns.steps} steps per planner -> {out}", flush=True)
    head = "planner", "steps", "falls", "plan fail", "soft n", "soft med", "soft max"
    head += "rigid med", "rigid max", "solve s"
    rows = []
    planners = [("height", "height", "robust"), (ns.case_set, ns.case_set, "robust")]
    if ns.policy or ns.only_policy:
        planners.append((f"policy {ns.case_set}", ns.case_set, "robust_feedback"))
    if ns.only_policy:
        planners = planners[-1:]
    for name, case_set, method in planners:
        folder = out / name.replace(" ", "_")
        res = mixed_ground.run(folder, case_set, ns.steps, seed=ns.seed, method=method)
        s = mixed_ground.summary(res.steps)
        rows.append((name, s))
        print(f"{name}: exit {res.exit_code}, {s}", flush=True)
    print(" | ".join(head))
    for name, s in rows:
        print(
            f"{name} | {s['steps']} | {s['falls']} | {s['planning_failures']} | "
            f"{s['soft_steps']} | {s['soft_median']:.1e} | {s['soft_max']:.1e} | "
            f"{s['rigid_median']:.1e} | {s['rigid_max']:.1e} | {s['solve_median_s']:.3f}"
        )


if __name__ == "__main__":
    main()
