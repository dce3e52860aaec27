"""The paper's study: plan a grid of start/goal apexes both ways and test every
plan in simulation. Results are JSON lines, one per (pair, method), written as
soon as each exists, so an interrupted run resumes where it stopped."""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from ..core.threads import one_thread_per_solver
from .progress import show_progress

# Grid (the paper does not give its values): apex heights 5-25 % above the
# leg length and speeds around a jog, as a running robot would use them.
DEFAULT_HEIGHTS = (1.05, 1.10, 1.15, 1.20, 1.25)
DEFAULT_SPEEDS = (0.8, 0.9, 1.0, 1.1, 1.2)
QUICK_HEIGHTS = (1.05, 1.25)
QUICK_SPEEDS = (0.8, 1.2)
METHODS = ("min_effort", "robust")
TIMING_FIELDS = ("wall_time", "total_time", "sim_time")


@dataclass(frozen=True)
class Grid:
    start_heights: tuple = DEFAULT_HEIGHTS
    start_speeds: tuple = DEFAULT_SPEEDS
    goal_heights: tuple = DEFAULT_HEIGHTS
    goal_speeds: tuple = DEFAULT_SPEEDS

    def pairs(self):
        axes = (self.start_heights, self.start_speeds, self.goal_heights, self.goal_speeds)
        for i, (h0, v0, h1, v1) in enumerate(itertools.product(*axes)):
            yield i, (h0, v0), (h1, v1)


def run_task(pair_id, start, goal, method, offsets, disturbances="height") -> dict:
    """Plan one pair one way and simulate it; never raises (the record says).
    disturbances other than "height": the disturbance study's methods and
    simulation grid (disturbance_study)."""
    from ..core.simulate import simulate_many
    from ..core.solver import PlanningError, plan_step
    from . import disturbance_study as study

    rec = {"pair": pair_id, "method": method, "start": list(start), "goal": list(goal)}
    config = study.config_for(method, disturbances)
    if disturbances != "height":
        rec["case_set"] = disturbances
        _prepare_once(config)  # total_time is then the call's, not the NLP builds'
    t0 = time.perf_counter()
    try:
        plan = plan_step(config, start, goal)
        stats = plan.solver
    except PlanningError as exc:
        plan, stats = None, exc.stats
        rec["error"] = f"{exc.code}: {exc}"
    rec["total_time"] = time.perf_counter() - t0
    rec["solved"] = plan is not None
    if stats is not None:
        rec.update(status=stats.status, iterations=stats.iterations, wall_time=stats.wall_time)
    rec["sims"] = []
    if plan is not None:
        t1 = time.perf_counter()
        if disturbances == "height":
            rec["sims"] = [r.record() for r in simulate_many(plan, offsets)]
        else:
            rec["sims"] = study.simulate_grid(plan, disturbances)
            rec.update(study.plan_figures(plan))
        rec["sim_time"] = time.perf_counter() - t1
    return rec


_PREPARED: set = set()


def _prepare_once(config) -> None:
    """Build this worker process's NLPs and solvers for config (solver.prepare)."""
    from ..core.solver import prepare

    if config.solver_key() not in _PREPARED:
        prepare(config)
        _PREPARED.add(config.solver_key())


def read_records(path) -> list:
    """Records of a results file; a torn last line (from a kill) is skipped."""
    out = []
    p = Path(path)
    if not p.exists():
        return out
    for line in p.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return out


def run_experiment(
    grid: Grid, out, workers=None, resume=False, offsets=None, limit=None, disturbances="height"
):
    from ..core.simulate import default_offsets
    from . import disturbance_study as study

    methods = METHODS if disturbances == "height" else study.METHODS

    offsets = offsets or default_offsets()
    out = Path(out)
    done = set()
    if resume:
        good = read_records(out)
        done = {(r["pair"], r["method"]) for r in good}
        out.write_text("".join(json.dumps(r) + "\n" for r in good))  # drop a torn line
    elif out.exists():
        out.unlink()
    tasks = [(i, s, g, m) for i, s, g in grid.pairs() for m in methods if (i, m) not in done]
    if limit is not None:
        tasks = tasks[:limit]
    total = len(tasks) + len(done)
    workers = workers or os.cpu_count() or 1
    one_thread_per_solver()
    started = time.monotonic()
    count = len(done)
    with open(out, "a") as fh, ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(run_task, *t, offsets, disturbances) for t in tasks]
        for fut in as_completed(futures):
            fh.write(json.dumps(fut.result()) + "\n")
            fh.flush()
            count += 1
            show_progress(count, total, time.monotonic() - started, count - len(done))
    print(file=sys.stderr)
    return time.monotonic() - started


def _floats(text):
    return tuple(float(v) for v in text.split(","))


def cmd_experiment(ns) -> int:
    from ..errors import CliError

    if ns.quick:
        grid = Grid(QUICK_HEIGHTS, QUICK_SPEEDS, QUICK_HEIGHTS, QUICK_SPEEDS)
    else:
        try:
            grid = Grid(
                *(
                    _floats(v)
                    for v in (ns.start_heights, ns.start_speeds, ns.goal_heights, ns.goal_speeds)
                )
            )
        except ValueError as exc:
            raise CliError(f"grid values must be comma-separated numbers: {exc}") from None
    if ns.workers is not None and ns.workers < 1:
        raise CliError("--workers must be at least 1")
    wall = run_experiment(
        grid, ns.out, ns.workers, ns.resume, limit=ns.limit, disturbances=ns.disturbances
    )
    print(f"experiment finished in {wall / 60:.1f} min -> {ns.out}")
    return 0


def cmd_report(ns) -> int:
    from ..errors import CliError
    from . import disturbance_study as study
    from .report import build_report, write_figures

    records = read_records(ns.results)
    if not records:
        raise CliError(f"no records in {ns.results}")
    report = build_report(records)
    # The disturbance study's records are simulated on soft ground too: the
    # paper's table (rigid ground alone) does not describe them.
    combined = any(r["method"] == "combined" for r in records)
    md = study.markdown(records) if combined else report.markdown()
    print(md)
    if ns.markdown:
        Path(ns.markdown).write_text(md + "\n")
    if ns.json:
        Path(ns.json).write_text(json.dumps(report.data, indent=1))
    if ns.figures:
        for path in write_figures(records, ns.figures):
            print(f"figure -> {path}")
        if combined:
            path = study.write_maps(records, Path(ns.figures) / "disturbance_maps.png")
            print(f"figure -> {path}")
    return 0


def add_commands(sub) -> None:
    from ..core.cases import CASE_SETS

    p = sub.add_parser("experiment", help="the paper's study over a grid of start/goal apexes")
    p.add_argument("--out", default="results.jsonl")
    p.add_argument("--workers", type=int, help="processes (default: one per core)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted run")
    p.add_argument("--quick", action="store_true", help="2 values per axis (16 pairs)")
    p.add_argument("--limit", type=int, help=argparse.SUPPRESS)
    p.add_argument(
        "--disturbances",
        choices=CASE_SETS,
        default="height",
        help="height: the paper's study; height+impedance, all: min-effort, height-robust and "
        "the combined robust plan over ground height x stiffness (x start-speed error)",
    )
    join = ",".join
    p.add_argument("--start-heights", default=join(map(str, DEFAULT_HEIGHTS)))
    p.add_argument("--start-speeds", default=join(map(str, DEFAULT_SPEEDS)))
    p.add_argument("--goal-heights", default=join(map(str, DEFAULT_HEIGHTS)))
    p.add_argument("--goal-speeds", default=join(map(str, DEFAULT_SPEEDS)))
    p.set_defaults(func=cmd_experiment)

    p = sub.add_parser("report", help="the paper's numbers from an experiment's results")
    p.add_argument("results")
    p.add_argument("--markdown", help="write the table as Markdown")
    p.add_argument("--json", help="write the numbers as JSON")
    p.add_argument("--figures", help="folder for the PNG figures")
    p.set_defaults(func=cmd_report)
