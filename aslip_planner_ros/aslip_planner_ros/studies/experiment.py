"""The paper's study: plan a grid of start/goal apexes both ways and test every
plan in simulation. Results are JSON lines, one per (pair, method), written as
soon as each exists, so an interrupted run resumes where it stopped."""

from __future__ import annotations

import itertools
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from .executor import executor
from .progress import show_progress

# Grid (the paper does not give its values): apex heights 5-25 % above the
# leg length and speeds around a jog, as a running robot would use them.
DEFAULT_HEIGHTS = (1.05, 1.10, 1.15, 1.20, 1.25)
DEFAULT_SPEEDS = (0.8, 0.9, 1.0, 1.1, 1.2)
QUICK_HEIGHTS = (1.05, 1.25)
QUICK_SPEEDS = (0.8, 1.2)
COMPARED = ("min_effort", "robust")  # the paper's two plans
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


def run_task(pair_id, start, goal, method, offsets, case_set="height") -> dict:
    """Plan one pair one way and simulate it; never raises (the record says).
    case_set other than "height": the disturbance study's methods and
    simulation grid (disturbance_study)."""
    from ..core.simulate import simulate_many
    from ..core.solve.solver import PlanningError
    from ..core.sweep import offset_sweep
    from . import disturbance_study as study

    rec = {"pair": pair_id, "method": method, "start": list(start), "goal": list(goal)}
    config = study.config_for(method, case_set)
    if case_set != "height":
        rec["case_set"] = case_set
        _planner().prepare_once(config)  # total_time is then the call's, not the NLP builds'
    t0 = time.perf_counter()
    try:
        plan = _planner().plan(start, goal, config=config)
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
        if case_set == "height":
            sims = simulate_many(plan, offsets)
            rec["sims"] = [r.record() for r in sims]
            if config.plan_method.plans_disturbances:
                # Between the cases too: the 11 offsets and the midpoints.
                rec["sweep"] = offset_sweep(plan, known=sims).record()
        else:
            rec["sims"] = study.simulate_grid(plan, case_set)
            rec.update(study.plan_figures(plan))
        rec["sim_time"] = time.perf_counter() - t1
    return rec


_PLANNER = None  # this worker process's planner.Planner: its solvers, kept between tasks


def _planner():
    global _PLANNER
    if _PLANNER is None:
        from ..core.solve.planner import Planner

        _PLANNER = Planner()
    return _PLANNER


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
    grid: Grid,
    out,
    workers=None,
    resume=False,
    offsets=None,
    limit=None,
    case_set="height",
    scheduler=None,
    methods=None,
):
    """Every (pair, method) task of grid into the records file out (one JSON
    line each, as it finishes), on a local pool of workers processes or on
    the Dask cluster at scheduler (studies/executor.py): the same records
    from either. methods: some of the study's (None: all of them; ValueError
    for others). Returns the wall time [s]."""
    from ..core.simulate import default_offsets
    from . import disturbance_study as study

    known = COMPARED if case_set == "height" else study.COMPARED
    if methods is None:
        methods = known
    elif not methods or any(m not in known for m in methods):
        raise ValueError(f"methods of the {case_set!r} study are {','.join(known)}; got {methods}")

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
    started = time.monotonic()
    count = len(done)
    with open(out, "a") as fh, executor(scheduler, workers) as (submit, completed):
        futures = [submit(run_task, *t, offsets, case_set) for t in tasks]
        for fut in completed(futures):
            fh.write(json.dumps(fut.result()) + "\n")
            fh.flush()
            count += 1
            show_progress(count, total, time.monotonic() - started, count - len(done))
    print(file=sys.stderr)
    return time.monotonic() - started
