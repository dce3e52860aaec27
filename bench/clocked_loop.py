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
the apex (median / p95 / max, the simulator's call; the medians of the planner
node's own time on the call and of what the call took beyond it), answers by source, the
largest set-point jump at a handover (all, and of prepared answers in force
while their set point still rested), prepared answers in force only after
that rest (moved), the handovers after the set point in force had moved
away from the new plan's and how many of those the simulator joined
(join_handover: the difference taken out before the new plan's earliest
touchdown; --sim join_handover=false: at once) and how many broke the
actuator's acceleration limit, the largest join acceleration, the largest apex errors, the
goals met (apex within 1e-3 m and 3.1e-3 m/s: 1e-3 of the default robot's
units) of those asked for, and the steps each took to be met (median, max;
1: met by the step it was first asked at), and the apexes the simulator
itself reached late (overr: its own work outran the robot's step on the
shared cores, and the world waited for it from the request on).
--crash-every S sends SIGSEGV to the planner's serving solver process every S
seconds of the run, while it solves (as a crash in IPOPT would end it; the
serving one: the child with no warm-up thread running whose CPU time grew
most, by over 0.1 s, in 0.5 s), from the simulator's start on; the kills are
counted (crash).
The planner's time_budget is its default (the touchdown deadline), its
fallback none.

    python bench/clocked_loop.py [--steps 1000] [--modes cold prepared ...] [--hog 0 2]
        [--goals soak|random] [--noise H V ...] [--set NAME=VALUE ...] [--sim NAME=VALUE ...]
        [--crash-every S]
        [--out /tmp/aslip_clocked] [--library /tmp/aslip_soak_library.npz]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import threading
import time
from pathlib import Path

import psutil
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


def _warming_up(child: psutil.Process) -> bool:
    """Whether a solver process runs a warm-up thread (niceness above 0: a reserve's)."""
    try:
        for thread in child.threads():
            with open(f"/proc/{child.pid}/task/{thread.id}/stat") as f:
                if int(f.read().rsplit(")", 1)[1].split()[16]) > 0:
                    return True
    except (OSError, psutil.Error, IndexError, ValueError):
        return True
    return False


def _serving_solver(planner: psutil.Process):
    """The planner's serving solver process (see the module's doc), or None."""
    try:
        kids = [c for c in planner.children() if "spawn_main" in " ".join(c.cmdline())]
        kids = [c for c in kids if not _warming_up(c)]
        before = {c.pid: sum(c.cpu_times()[:2]) for c in kids}
        time.sleep(0.5)
        grew = {c.pid: sum(c.cpu_times()[:2]) - before[c.pid] for c in kids if c.is_running()}
    except psutil.Error:
        return None
    busiest = max(grew, key=grew.get, default=None)
    return busiest if busiest is not None and grew[busiest] > 0.1 else None  # solving


class SolverCrashes:
    """A while_running hook: SIGSEGV to the serving solver process every period_s."""

    def __init__(self, period_s: float):
        self.period_s, self.kills, self._stop = period_s, [], threading.Event()

    def __call__(self, procs: dict) -> None:
        planner = psutil.Process(procs["planner_node"].pid)
        while not self._stop.wait(self.period_s):
            pid = None
            while pid is None and not self._stop.is_set():
                if procs["simulator_node"].poll() is not None:
                    return
                pid = _serving_solver(planner)  # None till one solves
            if pid is not None:
                os.kill(pid, signal.SIGSEGV)
                self.kills.append(pid)

    def stop(self) -> None:
        self._stop.set()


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
    crash_every=0.0,
) -> dict:
    sim = {**sim_params(out, steps, seed), "clock": "clocked"}
    sim["estimate_noise"] = [float(v) for v in noise]
    sim.update(sim_params_set or {})
    if goals == "random":
        sim.update(goal_mode="random")
    planner = {"prepare_next": prepare, "time_budget": 0.0, **(planner_params or {})}
    if library:
        planner["library"] = library
    crashes = SolverCrashes(crash_every) if crash_every > 0 else None
    t0 = time.monotonic()
    try:
        res = run_closed_loop(
            out / "run",
            planner,
            sim,
            timeout=120.0 + 3.0 * steps,
            cpu_hog=hog,
            while_running=crashes,
        )
    finally:
        if crashes is not None:
            crashes.stop()
    summary = clocked_summary(res.steps)
    summary.update(exit_code=res.exit_code, wall_s=time.monotonic() - t0, overruns=res.overruns)
    summary["crashes"] = len(crashes.kills) if crashes is not None else 0
    return summary


def line(name: str, c: dict) -> str:
    sources = " ".join(f"{k}={v}" for k, v in sorted(c["sources"].items()))
    return (
        f"{name:<30} {c['steps']:>5} {c['late']:>4} {c['no_plan']:>7} "
        f"{c.get('no_plan_prepared', 0):>8} {c['falls']:>5} "
        f"{1e3 * c['latency_median_s']:>8.1f} {1e3 * c['latency_p95_s']:>8.1f} "
        f"{1e3 * c['latency_max_s']:>8.1f} {1e3 * c['node_latency_median_s']:>8.1f} "
        f"{1e3 * c['outside_latency_median_s']:>8.1f} {c['largest_jump_m']:>9.1e} "
        f"{c['largest_unflagged_jump_m']:>9.1e} {c['prepared_after_rest']:>5} "
        f"{c['handovers_joined']:>4}/{c['handovers_apart']:<4} {c['handovers_over_limit']:>4} "
        f"{c['largest_join_accel_mps2']:>6.1f} "
        f"{c['largest_height_error_m']:>9.1e} "
        f"{c['largest_speed_error_mps']:>9.1e} "
        f"{c['goals_met']:>4}/{c['goals']:<4} {c['goal_delay_median']:>5.1f} "
        f"{c['goal_delay_max']:>4} {c.get('overruns', 0):>5} {c.get('crashes', 0):>5}  {sources}"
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
    ap.add_argument(
        "--crash-every",
        type=float,
        default=0.0,
        metavar="S",
        help="SIGSEGV to the serving solver process every S seconds (0: none)",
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
        f"{'lat med':>8} {'lat p95':>8} {'lat max':>8} {'node med':>8} {'out med':>8} "
        f"{'jump':>9} {'jump prep':>9} "
        f"{'moved':>5} {'joined':>9} {'over':>4} {'join a':>6} "
        f"{'height e':>9} {'speed e':>9} {'goals met':>9} {'delay':>5} "
        f"{'max':>4} {'overr':>5} {'crash':>5}  answers   (ms, m, m/s; node med: the planner "
        "node's own time on a call, out med: the call's time beyond it; joined: handovers "
        "after the set point had moved, taken over by a join of the set points; over: of those, "
        "over the acceleration limit (a jump is); join a: largest join acceleration [m/s^2]; "
        "delay: steps to meet a "
        "goal; overr: apexes the simulator reached late, the world waiting for it; crash: solver "
        "processes killed by --crash-every)",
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
            where,
            ns.steps,
            prepare,
            lib_path,
            hog,
            ns.seed,
            ns.goals,
            nz,
            params,
            sim_set,
            ns.crash_every,
        )
        results[name] = c
        print(line(name, c), flush=True)
    (out / "clocked_loop.json").write_text(json.dumps(results, indent=1))
    print(f"figures: {out / 'clocked_loop.json'}")


if __name__ == "__main__":
    main()
