"""`aslip library build`: solve a grid of start/goal apexes into a gait library,
on a local process pool or on a Dask distributed cluster.

Dask (not Ray) because its futures API is the concurrent.futures one the local
pool already uses, a cluster is one `dask scheduler` plus `dask worker` per
machine with nothing else to run, and LocalCluster tests the same path in CI.

Each finished grid point is written to LIB.parts/ at once, so an interrupted
build resumes without redoing work; the library file is assembled at the end.
"""

from __future__ import annotations

import itertools
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import as_completed as local_completed
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..core.cases import CASE_SETS, case_set
from ..core.config import PlannerConfig
from ..core.library import GaitLibrary, consolidate, save_shard, solve_grid_point
from ..core.threads import one_thread_per_solver
from ..world.samples import WIDE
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


@contextmanager
def executor(scheduler: str | None, workers: int | None):
    """(submit, as_completed) of a local process pool or a Dask cluster."""
    if not scheduler:
        one_thread_per_solver()
        with ProcessPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
            yield pool.submit, local_completed
        return
    from distributed import Client
    from distributed import as_completed as dask_completed

    with Client(scheduler) as client:

        def submit(fn, *args):
            return client.submit(fn, *args, pure=False)

        yield submit, dask_completed


def build_library(out, points, config: PlannerConfig, scheduler=None, workers=None) -> Path:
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
        futures = [submit(solve_grid_point, cfg, i, key) for i, key in todo]
        for n, fut in enumerate(completed(futures), 1):
            save_shard(fut.result(), parts)
            show_progress(done + n, len(points), time.monotonic() - t0, n)
    print(file=sys.stderr)
    return consolidate(parts, len(points), config, out)


def cmd_library_build(ns) -> int:
    from ..errors import CliError

    if ns.points_per_axis < 2:
        raise CliError("--points-per-axis must be at least 2")
    try:
        heights = axis([float(v) for v in ns.heights.split(",")], ns.points_per_axis)
        speeds = axis([float(v) for v in ns.speeds.split(",")], ns.points_per_axis)
    except ValueError as exc:
        raise CliError(f"--heights and --speeds take LOW,HIGH: {exc}") from None
    points = grid_points(heights, speeds, ns.max_dheight, ns.max_dspeed)
    print(
        f"{len(points)} grid points ({ns.points_per_axis} per axis, one-step changes up to "
        f"{ns.max_dheight:g} in height and {ns.max_dspeed:g} in speed), "
        f"{'Dask at ' + ns.scheduler if ns.scheduler else 'local process pool'}"
    )
    base = PlannerConfig()
    config = base.with_(disturbances=case_set(ns.case_set, base.model))
    path = build_library(ns.out, points, config, ns.scheduler, ns.workers)
    lib = GaitLibrary.load(path)
    ok = {m: int(lib._data[f"{m}_ok"].sum()) for m in ("robust", "min_effort")}
    print(f"library {path}: {len(lib)} points, solved {ok}")
    return 0


def cmd_library_info(ns) -> int:
    from ..core.library import LibraryError
    from ..errors import CliError

    try:
        lib = GaitLibrary.load(ns.library)
    except LibraryError as exc:
        raise CliError(str(exc)) from None
    lo, hi = lib.bounds
    ok = {m: int(lib._data[f"{m}_ok"].sum()) for m in ("robust", "min_effort")}
    print(f"{ns.library}: {len(lib)} grid points, solved {ok}")
    print(
        f"start height {lo[0]:g}-{hi[0]:g}, start speed {lo[1]:g}-{hi[1]:g}, "
        f"goal height {lo[2]:g}-{hi[2]:g}, goal speed {lo[3]:g}-{hi[3]:g}"
    )
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser("library", help="gait libraries for warm-started planning")
    lsub = p.add_subparsers(dest="library_command", required=True)
    b = lsub.add_parser("build", help="solve a grid of start/goal apexes")
    b.add_argument("--out", required=True, help="library file (.npz)")
    b.add_argument("--points-per-axis", type=int, default=5)
    # Default: the operating envelope of the wide benchmark sample.
    b.add_argument("--heights", default=f"{WIDE.height[0]},{WIDE.height[1]}")
    b.add_argument("--speeds", default=f"{WIDE.speed[0]},{WIDE.speed[1]}")
    b.add_argument("--max-dheight", type=float, default=WIDE.max_dheight)
    b.add_argument("--max-dspeed", type=float, default=WIDE.max_dspeed)
    b.add_argument("--workers", type=int, help="local processes (default: one per core)")
    b.add_argument(
        "--case-set",
        choices=CASE_SETS,
        default="height",
        help="the robust cases the library serves (core.cases; default options)",
    )
    b.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://10.0.0.5:8786")
    b.set_defaults(func=cmd_library_build)
    i = lsub.add_parser("info", help="what a library holds")
    i.add_argument("library")
    i.set_defaults(func=cmd_library_info)
