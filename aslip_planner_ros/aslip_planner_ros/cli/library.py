"""`aslip library build` and `aslip library info`: gait libraries."""

from __future__ import annotations

from ..core.cases import CASE_SETS, case_set
from ..core.config import PlannerConfig
from ..core.solve.library import METHODS, GaitLibrary, LibraryError
from ..core.sweep import SWEEP_POINTS
from ..errors import CliError
from ..world.samples import WIDE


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
    b.add_argument(
        "--sweep",
        type=int,
        default=SWEEP_POINTS,
        help=f"simulate every robust entry at this many ground offsets over its range and "
        f"report the largest apex errors (core.sweep; default {SWEEP_POINTS}, 0: none)",
    )
    b.set_defaults(func=cmd_library_build)
    i = lsub.add_parser("info", help="what a library holds")
    i.add_argument("library")
    i.set_defaults(func=cmd_library_info)


def cmd_library_build(ns) -> int:
    from ..studies.executor import SchedulerError
    from ..studies.library_build import axis, build_library, grid_points

    if ns.points_per_axis < 2:
        raise CliError("--points-per-axis must be at least 2")
    if ns.sweep == 1 or ns.sweep < 0:
        raise CliError("--sweep takes 0 (none) or at least 2 offsets")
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
    try:
        path = build_library(ns.out, points, config, ns.scheduler, ns.workers, ns.sweep)
    except SchedulerError as exc:
        raise CliError(str(exc)) from None
    lib = GaitLibrary.load(path)
    ok = {m: lib.solved(m) for m in METHODS}
    print(f"library {path}: {len(lib)} points, solved {ok}")
    return 0


def cmd_library_info(ns) -> int:
    try:
        lib = GaitLibrary.load(ns.library)
    except LibraryError as exc:
        raise CliError(str(exc)) from None
    lo, hi = lib.bounds
    ok = {m: lib.solved(m) for m in METHODS}
    print(f"{ns.library}: {len(lib)} grid points, solved {ok}")
    print(
        f"start height {lo[0]:g}-{hi[0]:g}, start speed {lo[1]:g}-{hi[1]:g}, "
        f"goal height {lo[2]:g}-{hi[2]:g}, goal speed {lo[3]:g}-{hi[3]:g}"
    )
    return 0
