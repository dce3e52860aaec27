"""Clocked closed loop: the robot's time runs on while the planner works.

Planner, simulator (clock: clocked) and recorder as three processes over
loopback DDS, on the soak's ground and goals (aslip_planner_ros.studies.soak:
mixed terrain of 7 cm stairs and 2 % ramps, bumps uniform in +-1 cm, goal
speed cycling 0.6 -> 1.4 -> 0.6 -> 1.0 sqrt(g l0) every 25 steps), per mode:

    cold          no preparation, no library (every plan solved at its apex)
    library       no preparation, the soak's gait library
    prepared      prepare_next (each step solved a step ahead)
    prepared+lib  both
each of them once per --hog value (busy processes loading the machine).
--goals random replaces the soak's goal cycle with a new goal after every 1-3
steps (heights 1.02-1.25 l0, speeds 0.6-1.4 sqrt(g l0), from --seed; the
simulator's goal_mode random), sent in each request as a controller would.
--noise H V makes the robot's apex estimate noisy: each apex it reports is the
true one plus normal errors of std H [m] and V [m/s] (the simulator's
estimate_noise; l0 = 1 m, g = 9.81, so 0.01 m/s is 0.0032 sqrt(g l0)); one run
per pair given, e.g. --noise 0 0 0.005 0.0313. --set and --sim set planner
and simulator parameters of every run (e.g. --set chord_steps=0, --sim
goal_ahead=false: each goal only in its request, none published ahead;
--sim answer_loss=0.2 run_prepared=false: a fifth of the answers lost, and no
prepared step run in their place).

Prints per mode: late steps, steps without a new plan (and of those, the
steps that ran the planner's prepared step from the apex: run_prepared), falls, the latency at
the apex (median / p95 / max, the simulator's call), answers by source, the
largest set-point jump at a handover (all, and of prepared answers in force
while their set point still rested), prepared answers in force only after
that rest (moved: they take over with a jump), the largest apex errors, the
goals met (apex within 1e-3 m and 3.1e-3 m/s: 1e-3 of the default robot's
units) of those asked for, and the steps each took to be met (median, max;
1: met by the step it was first asked at).
The planner's time_budget is its default (the touchdown deadline), its
fallback none.

    python bench/clocked_loop.py [--steps 1000] [--modes cold prepared ...] [--hog 0 2]
        [--goals soak|random] [--noise H V ...] [--set NAME=VALUE ...] [--sim NAME=VALUE ...]
        [--out /tmp/aslip_clocked] [--library /tmp/aslip_soak_library.npz]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import yaml

from aslip_planner_ros.studies.soak import build_soak_library, sim_params
from aslip_planner_ros.tools.bag_report import clocked_summary
from aslip_planner_ros.tools.closed_loop import run_closed_loop

MODES = {  # name: (prepare_next, use the library)
    "cold": (False, False),
    "library": (False, True),
    "prepared": (True, False),
    "prepared+lib": (True, True),
}


def run_mode(
    out: Path,
    steps: int,
    prepare: bool,
    library: str,
    hog: int,
    seed: int,
    goals: str = "soak",
    noise=(0.0, 0.0),
    planner_params=None,
    sim_params_set=None,
) -> dict:
    sim = {**sim_params(out, steps, seed), "clock": "clocked"}
    sim["estimate_noise"] = [float(v) for v in noise]
    sim.update(sim_params_set or {})
    if goals == "random":
        sim.update(goal_mode="random")
    planner = {"prepare_next": prepare, "time_budget": 0.0, **(planner_params or {})}
    if library:
        planner["library"] = library
    t0 = time.monotonic()
    res = run_closed_loop(out / "run", planner, sim, timeout=120.0 + 3.0 * steps, cpu_hog=hog)
    summary = clocked_summary(res.steps)
    summary.update(exit_code=res.exit_code, wall_s=time.monotonic() - t0)
    return summary


def line(name: str, c: dict) -> str:
    sources = " ".join(f"{k}={v}" for k, v in sorted(c["sources"].items()))
    return (
        f"{name:<30} {c['steps']:>5} {c['late']:>4} {c['no_plan']:>7} "
        f"{c.get('no_plan_prepared', 0):>8} {c['falls']:>5} "
        f"{1e3 * c['latency_median_s']:>8.1f} {1e3 * c['latency_p95_s']:>8.1f} "
        f"{1e3 * c['latency_max_s']:>8.1f} {c['largest_jump_m']:>9.1e} "
        f"{c['largest_unflagged_jump_m']:>9.1e} {c['prepared_after_rest']:>5} "
        f"{c['largest_height_error_m']:>9.1e} "
        f"{c['largest_speed_error_mps']:>9.1e} "
        f"{c['goals_met']:>4}/{c['goals']:<4} {c['goal_delay_median']:>5.1f} "
        f"{c['goal_delay_max']:>4}  {sources}"
    )


def _assignments(items, flag: str) -> dict:
    """NAME=VALUE items as a dict of YAML values."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"{flag} wants NAME=VALUE, got {item!r}")
        out[name] = yaml.safe_load(value)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES))
    ap.add_argument(
        "--hog", type=int, nargs="+", default=[0, 2], help="busy processes, one run per value"
    )
    ap.add_argument("--out", default="/tmp/aslip_clocked")
    ap.add_argument("--library", default="/tmp/aslip_soak_library.npz")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--goals", choices=("soak", "random"), default="soak")
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.0])
    ap.add_argument(
        "--set",
        nargs="+",
        default=[],
        metavar="NAME=VALUE",
        help="planner parameters of every run, e.g. chord_steps=0 (a YAML value each)",
    )
    ap.add_argument(
        "--sim",
        nargs="+",
        default=[],
        metavar="NAME=VALUE",
        help="simulator parameters of every run, e.g. goal_ahead=false",
    )
    ns = ap.parse_args()
    out = Path(ns.out)
    lib = ""
    if any(MODES[m][1] for m in ns.modes):
        lib = str(build_soak_library(Path(ns.library)))
    if len(ns.noise) % 2:
        raise SystemExit("--noise takes pairs: height std [m], speed std [m/s]")
    noises = list(zip(ns.noise[::2], ns.noise[1::2]))
    params, sim_set = _assignments(ns.set, "--set"), _assignments(ns.sim, "--sim")
    runs = [(m, hog, nz) for nz in noises for hog in ns.hog for m in ns.modes]
    print(
        f"{'mode':<30} {'steps':>5} {'late':>4} {'no plan':>7} {'ran prep':>8} {'falls':>5} "
        f"{'lat med':>8} {'lat p95':>8} {'lat max':>8} {'jump':>9} {'jump prep':>9} "
        f"{'moved':>5} {'height e':>9} {'speed e':>9} {'goals met':>9} {'delay':>5} "
        f"{'max':>4}  answers   (ms, m, m/s; delay: steps to meet a goal)",
        flush=True,
    )
    results = {}
    for mode, hog, nz in runs:
        name = mode + (f" +hog{hog}" if hog else "")
        name += f" +noise{nz[0]:g},{nz[1]:g}" if any(nz) else ""
        prepare, use_lib = MODES[mode]
        where = out / name.replace(" ", "_").replace("+", "_").replace(",", "_")
        if where.exists():
            raise SystemExit(f"{where} exists: choose a new --out")
        where.mkdir(parents=True)
        lib_path = lib if use_lib else ""
        c = run_mode(
            where, ns.steps, prepare, lib_path, hog, ns.seed, ns.goals, nz, params, sim_set
        )
        results[name] = c
        print(line(name, c), flush=True)
    (out / "clocked_loop.json").write_text(json.dumps(results, indent=1))
    print(f"figures: {out / 'clocked_loop.json'}")


if __name__ == "__main__":
    main()
