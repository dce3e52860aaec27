"""`aslip experiment` and `aslip report`: the paper's study and its numbers."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..core.cases import CASE_SETS
from ..errors import CliError
from ..studies.experiment import DEFAULT_HEIGHTS, DEFAULT_SPEEDS


def add_commands(sub) -> None:
    p = sub.add_parser("experiment", help="the paper's study over a grid of start/goal apexes")
    p.add_argument("--out", default="results.jsonl")
    p.add_argument("--workers", type=int, help="processes (default: one per core)")
    p.add_argument(
        "--scheduler",
        help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (default: the local pool)",
    )
    p.add_argument("--resume", action="store_true", help="continue an interrupted run")
    p.add_argument("--quick", action="store_true", help="2 values per axis (16 pairs)")
    p.add_argument("--limit", type=int, help=argparse.SUPPRESS)
    p.add_argument(
        "--case-set",
        "--disturbances",  # the name before 0.9: an alias
        dest="case_set",
        choices=CASE_SETS,
        default="height",
        help="height: the paper's study; height+impedance, all: min-effort, height-robust, "
        "the combined robust plan and the policy plan over ground height x stiffness (x "
        "start-speed error) (--disturbances: an alias)",
    )
    p.add_argument(
        "--methods",
        help="comma-separated: the plans to run (default all; height: min_effort,robust; "
        "height+impedance, all: min_effort,robust,combined,policy; policy plans take "
        "seconds to a minute each)",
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


def floats(text):
    return tuple(float(v) for v in text.split(","))


def cmd_experiment(ns) -> int:
    from ..studies.executor import SchedulerError
    from ..studies.experiment import QUICK_HEIGHTS, QUICK_SPEEDS, Grid, run_experiment

    if ns.quick:
        grid = Grid(QUICK_HEIGHTS, QUICK_SPEEDS, QUICK_HEIGHTS, QUICK_SPEEDS)
    else:
        try:
            grid = Grid(
                *(
                    floats(v)
                    for v in (ns.start_heights, ns.start_speeds, ns.goal_heights, ns.goal_speeds)
                )
            )
        except ValueError as exc:
            raise CliError(f"grid values must be comma-separated numbers: {exc}") from None
    if ns.workers is not None and ns.workers < 1:
        raise CliError("--workers must be at least 1")
    methods = tuple(m for m in ns.methods.split(",") if m) if ns.methods else None
    try:
        wall = run_experiment(
            grid,
            ns.out,
            ns.workers,
            ns.resume,
            limit=ns.limit,
            case_set=ns.case_set,
            scheduler=ns.scheduler,
            methods=methods,
        )
    except SchedulerError as exc:
        raise CliError(str(exc)) from None
    except ValueError as exc:
        raise CliError(str(exc)) from None
    print(f"experiment finished in {wall / 60:.1f} min -> {ns.out}")
    return 0


def cmd_report(ns) -> int:
    from ..studies import disturbance_study as study
    from ..studies.experiment import read_records
    from ..studies.report import build_report, write_figures

    records = read_records(ns.results)
    if not records:
        raise CliError(f"no records in {ns.results}")
    report = build_report(records)
    # The disturbance study's records are simulated on soft ground too: the
    # paper's table (rigid ground alone) does not describe them.
    combined = study.is_study(records)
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
