"""1,000-step closed loop: goal schedule, mixed terrain, gait library, bag.

Planner, simulator and recorder run as separate processes over loopback DDS
(aslip_planner_ros.studies.soak says what the run is). Prints falls, planning
failures, the largest apex errors, plan latency (median / p95 / max, as the
simulator saw each call) and the memory (RSS, with child processes) of the
planner and the simulator after the first 10 steps and at the end.

    python bench/soak.py [--steps 1000] [--out /tmp/aslip_soak] [--library LIB.npz]

The library (built once, about a minute on 2 cores) is kept at --library.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from aslip_planner_ros.studies.soak import build_soak_library, run_soak
from aslip_planner_ros.tools.bag_report import plot_bag, read_bag, summary_rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--out", default="/tmp/aslip_soak")
    ap.add_argument("--library", default="/tmp/aslip_soak_library.npz")
    ap.add_argument("--plot", default="", help="PNG of the per-step figures")
    ap.add_argument("--seed", type=int, default=0)
    ns = ap.parse_args()
    out = Path(ns.out)
    if (out / "run").exists():
        raise SystemExit(f"{out / 'run'} exists: choose a new --out")
    t0 = time.monotonic()
    lib = build_soak_library(Path(ns.library))
    print(f"library {lib} ready after {time.monotonic() - t0:.0f} s", flush=True)
    t1 = time.monotonic()
    fig = run_soak(out, ns.steps, lib, seed=ns.seed)
    print(f"{ns.steps} steps in {time.monotonic() - t1:.0f} s")
    for line in fig.lines():
        print(line)
    (out / "soak.json").write_text(
        json.dumps({k: v for k, v in fig.__dict__.items() if k != "records"}, indent=1)
    )
    bag = read_bag(out / "run" / "bag")
    n = sum(bag.topics.values())
    print(f"bag {out / 'run' / 'bag'}: {n} messages, {len(bag.steps)} step results")
    if ns.plot:
        plot_bag(bag, summary_rows(fig.records), ns.plot)
        print(f"plot {ns.plot}")


if __name__ == "__main__":
    main()
