"""How far past its time budget the solver process answers a budgeted call.

The planner node answers every budgeted call itself within the budget +
node.planner.answers.ANSWER_MARGIN_S, whatever the solver process does; this measures
what that margin has to cover when the process works normally: IPOPT stops at
its first iteration past the deadline (a robust iteration can take tens of
ms), then the read-out (or the fallback) and the trip through the pipe.

Requests: --requests pairs of the wide envelope (`world.samples.wide_pairs`,
seed 7), each solved cold from a given leg state in one solver process
(process.supervisor.SolverWorker, warmed up as the node's), for each budget and fallback.
Prints per budget and fallback: answers by code, and the overshoot (answer
time - budget) median / 95th percentile / max [ms]. A negative overshoot is a
plan (or fallback) ready before the budget ran out.

    python bench/answer_bound.py [--requests 10] [--budgets 0.03 0.1 0.2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.requests import StepRequest
from aslip_planner_ros.process.protocol import SOLVE
from aslip_planner_ros.process.supervisor import SolverWorker
from aslip_planner_ros.world.samples import wide_pairs

LEG = (0.9, 0.0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=10)
    ap.add_argument("--budgets", type=float, nargs="+", default=[0.03, 0.1, 0.2])
    ap.add_argument("--fallbacks", nargs="+", default=["none", "min_effort"])
    ns = ap.parse_args()
    cfg = PlannerConfig().to_dict()
    warm_up = {"config": cfg, "library": "", "learn": False, "leg_states": True}
    t0 = time.perf_counter()
    worker = SolverWorker(warm_up)
    worker.prepared.result(timeout=600)
    print(f"solver process warmed up in {time.perf_counter() - t0:.1f} s", flush=True)
    pairs = wide_pairs(ns.requests, seed=7)
    print(f"{'fallback':<11} {'budget [s]':>10} {'answers':<28} overshoot [ms]: median p95 max")
    try:
        for fallback in ns.fallbacks:
            for budget in ns.budgets:
                over, codes = [], {}
                for start, goal in pairs:
                    request = StepRequest(start, goal, LEG, budget)
                    job = dict(config=cfg, request=request, fallback=fallback)
                    t = time.perf_counter()
                    out = worker.submit(SOLVE, job).result(timeout=600)
                    over.append(time.perf_counter() - t - budget)
                    code = out.code + ("+plan" if out.plan is not None else "")
                    codes[code] = codes.get(code, 0) + 1
                ms = 1e3 * np.asarray(over)
                answers = " ".join(f"{k}={v}" for k, v in sorted(codes.items()))
                print(
                    f"{fallback:<11} {budget:>10.3f} {answers:<28} "
                    f"{np.median(ms):7.1f} {np.percentile(ms, 95):7.1f} {ms.max():7.1f}",
                    flush=True,
                )
    finally:
        worker.close()


if __name__ == "__main__":
    main()
