"""How closely can one time-indexed input bring soft-ground cases to the goal?

A soft-ground case at offset 0 touches down with the nominal case, at the same
time and leg angle, and then meets the same set point; the robust problem
minimises its goal error (a slack, problem._apex_conditions). This script
plans the height+impedance case set for two start/goal pairs with a finer
stance mesh, more control points and looser actuator limits than the
defaults, and prints, per soft case, the goal error the plan predicts and the
one the testing simulation finds on that ground. If those errors came from the
discretisation or from the limits, they would shrink here.

(The first pair's time includes building that variant's NLP.)

    python bench/twin_case_limits.py [--fine]   # about 5 min; --fine adds 96 stance nodes (+4 min)
"""

from __future__ import annotations

import argparse
import time

from aslip_planner_ros.core.cases import case_set
from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.model import ModelParams
from aslip_planner_ros.core.simulate import simulate
from aslip_planner_ros.core.solve.solver import PlanningError, plan_step

PAIRS = (((1.1, 1.0), (1.1, 1.0)), ((1.1, 1.0), (1.15, 1.1)))
# label: (stance nodes, control points, model)
VARIANTS = {
    "defaults": (24, 20, ModelParams()),
    "stance nodes 48": (48, 20, ModelParams()),
    "nodes 48, control points 40": (48, 40, ModelParams()),
    "accel limit 20 g": (24, 20, ModelParams(accel_max=20.0)),
    "accel 50 g, r0 from 0.3 l0": (24, 20, ModelParams(accel_max=50.0, r0_min=0.3)),
}
FINE = {"nodes 96, control points 40": (96, 40, ModelParams())}


def error(a: float, b: float) -> float:
    return max(abs(a), abs(b))


def run(label: str, stance: int, points: int, model: ModelParams) -> None:
    base = PlannerConfig(model=model, nodes=(12, stance, 12), control_points=points)
    cfg = base.with_(disturbances=case_set("height+impedance", model), max_wall_time=600.0)
    for start, goal in PAIRS:
        t0 = time.perf_counter()
        try:
            plan = plan_step(cfg, start, goal)
        except PlanningError as exc:
            print(f"{label:<28} {start} -> {goal}: {exc.code}", flush=True)
            continue
        took = time.perf_counter() - t0
        cells = []
        for case, (dh, dv) in zip(plan.cases, plan.goal_errors()):
            spec = case.case
            if not spec.compliant:
                continue
            sim = simulate(plan, spec.offset, params=model, ground=spec.ground)
            got = error(sim.apex_height_error, sim.apex_speed_error) if sim.success else None
            cells.append(
                f"k {spec.ground_stiffness:g}: {error(dh, dv):.3f}/{got:.3f}"
                if got is not None
                else f"k {spec.ground_stiffness:g}: {error(dh, dv):.3f}/{sim.reason}"
            )
        print(f"{label:<28} {start} -> {goal} {took:6.1f} s  " + "  ".join(cells), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fine", action="store_true", help="also 96 stance nodes (slow)")
    ns = ap.parse_args()
    print("per soft case: goal error predicted by the plan / found by the simulation")
    for label, args in {**VARIANTS, **(FINE if ns.fine else {})}.items():
        run(label, *args)


if __name__ == "__main__":
    main()
