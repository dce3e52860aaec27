"""`aslip library build`: solve a grid of start/goal apexes into a gait library,
on a local process pool or on a Dask distributed cluster.

(studies/executor.py says why Dask.)

Each finished grid point is written to LIB.parts/ at once, so an interrupted
build resumes without redoing work; the library file is assembled at the end.
"""

from __future__ import annotations

import itertools
import math
import sys
import time
from pathlib import Path

import numpy as np

from ..core.config import PlannerConfig
from ..core.solve.library import METHODS, consolidate, save_shard, solve_grid_point
from ..core.sweep import OffsetSweep, summary, summary_lines
from .executor import executor
from .progress import show_progress


def grid_points(heights, speeds, max_dheight=math.inf, max_dspeed=math.inf) -> list:
    """Every (start height, start speed, goal height, goal speed) of the axes
    whose one-step changes stay within the limits (a step that changes more
    than a robot asks for is not worth a library entry)."""
    tol = 1e-9
    return [
        tuple(float(v) for v in p)
        for p in itertools.product(heights, speeds, heights, speeds)
        if abs(p[2] - p[0]) <= max_dheight + tol and abs(p[3] - p[1]) <= max_dspeed + tol
    ]


def axis(lo_hi, n) -> list:
    lo, hi = lo_hi
    return [float(v) for v in np.round(np.linspace(lo, hi, n), 10)]


def build_library(
    out, points, config: PlannerConfig, scheduler=None, workers=None, sweep_points=0
) -> Path:
    """The library file of points solved with config; with sweep_points,
    every robust entry is also simulated at that many ground offsets over its
    range (core.sweep) and the summary printed (sweep_report reads it again)."""
    out = Path(out)
    parts = out.with_name(out.name + ".parts")
    parts.mkdir(parents=True, exist_ok=True)
    todo = [(i, k) for i, k in enumerate(points) if not (parts / f"{i:06d}.npz").exists()]
    done = len(points) - len(todo)
    if done:
        print(f"resuming: {done} of {len(points)} grid points already solved", file=sys.stderr)
    t0 = time.monotonic()
    cfg = config.to_dict()
    with executor(scheduler, workers) as (submit, completed):
        futures = [submit(solve_grid_point, cfg, i, key, sweep_points) for i, key in todo]
        for n, fut in enumerate(completed(futures), 1):
            save_shard(fut.result(), parts)
            show_progress(done + n, len(points), time.monotonic() - t0, n)
    print(file=sys.stderr)
    if sweep_points:
        for line in sweep_report(parts, len(points)):
            print(line)
    return consolidate(parts, len(points), config, out)


def sweep_report(parts: Path, n_points: int) -> list:
    """Summary lines of the offset sweeps kept in a build's grid-point files,
    per method that has them (a resumed build's earlier points included)."""
    lines = []
    for m in METHODS:
        sweeps = []
        for i in range(n_points):
            with np.load(parts / f"{i:06d}.npz") as shard:
                if f"{m}_sweep_errors" in shard.files:
                    offsets = shard[f"{m}_sweep_offsets"].tolist()
                    sweeps.append(OffsetSweep(offsets, shard[f"{m}_sweep_errors"].tolist()))
        if sweeps:
            lines += summary_lines(summary(sweeps), f"{m} entries")
    return lines
