"""`aslip simulate` and `aslip compare`: plans tested in the forward simulation."""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import CliError
from .options import load_plan, plan_or_fail


def add_commands(sub) -> None:
    p = sub.add_parser("simulate", help="test a plan on disturbed ground")
    p.add_argument("plan")
    p.add_argument("--offsets", type=float, nargs="+", help="default: 11 in [-0.1, 0.1]")
    p.add_argument(
        "--ground-stiffness",
        type=float,
        nargs="+",
        metavar="K",
        help="compliant ground in series with the leg [m g / l0] (inf = rigid): one table each",
    )
    p.add_argument(
        "--ground-damping", type=float, default=0.0, metavar="B", help="[m sqrt(g / l0)]"
    )
    p.add_argument(
        "--start-error",
        type=float,
        nargs=2,
        action="append",
        metavar=("DH", "DV"),
        help="the true start apex is off by DH [l0], DV [sqrt(g l0)] (repeat for a grid)",
    )
    p.add_argument(
        "--case",
        action="append",
        metavar="CASE",
        help="simulate these disturbance cases instead of the grid: name=value,... of any "
        "disturbance kind's parameters, e.g. offset=0.02,ground_stiffness=40,"
        "ground_damping=0.89 (repeat for more)",
    )
    p.add_argument("--out", help="results file (JSON)")
    p.add_argument("--plot")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("compare", help="plan both ways and compare them in simulation")
    p.add_argument("--start", type=float, nargs=2, default=[1.1, 1.0], metavar=("H", "V"))
    p.add_argument("--goal", type=float, nargs=2, default=[1.1, 1.0], metavar=("H", "V"))
    p.add_argument("--out-dir", default="demo_output")
    p.set_defaults(func=cmd_compare)


def format_table(results) -> str:
    lines = [
        f"{'offset':>7} {'result':<18} {'height err':>11} {'speed err':>11} "
        f"{'force':>6} {'leg':>6} {'compr':>6}"
    ]
    for r in results:
        he = f"{r.apex_height_error:+.2e}" if r.success else "-"
        ve = f"{r.apex_speed_error:+.2e}" if r.success else "-"
        figs = (
            f"{r.peak_leg_force:6.2f} {r.min_leg_length:6.3f} {r.max_compression:6.3f}"
            if r.success
            else f"{'-':>6} {'-':>6} {'-':>6}"
        )
        lines.append(f"{r.offset:+7.3f} {r.reason:<18} {he:>11} {ve:>11} {figs}")
    lines.append("force: peak leg force [m g]; leg: shortest leg [l0]; compr: spring [l0]")
    return "\n".join(lines)


def _offsets(values):
    import math

    from ..core.simulate import default_offsets

    if values is None:
        return default_offsets()
    if not all(math.isfinite(v) and abs(v) < 0.5 for v in values):
        raise CliError(f"offsets must be finite with |offset| < 0.5, got {values}")
    return list(values)


def _grounds(ns) -> list:
    """The grounds to simulate on: rigid, or one per --ground-stiffness."""
    import math

    from ..core.model import Ground

    if not ns.ground_stiffness:
        return [Ground()]
    grounds = [Ground(k, ns.ground_damping) for k in ns.ground_stiffness]
    for g in grounds:
        try:
            g.validate()
        except ValueError as exc:
            raise CliError(str(exc)) from None
    return [Ground() if math.isinf(g.stiffness) else g for g in grounds]


def _simulate_cases(plan, texts, out) -> int:
    """`aslip simulate --case`: each case in its own world (simulate_case)."""
    from ..core.cases import parse_case
    from ..core.simulate import simulate_case

    try:
        specs = [parse_case(t) for t in texts]
    except ValueError as exc:
        raise CliError(str(exc)) from None
    results = [simulate_case(plan, spec) for spec in specs]
    rows = format_table(results).splitlines()
    print(rows[0] + "  case")
    for row, spec in zip(rows[1:], specs):
        print(f"{row}  {spec.label()}")
    if out:
        Path(out).write_text(json.dumps([r.record() for r in results], indent=1))
        print(f"results -> {out}")
    return 0


def cmd_simulate(ns) -> int:
    import math

    from ..core.simulate import simulate

    plan = load_plan(ns.plan)
    if ns.case:
        if ns.offsets or ns.ground_stiffness or ns.start_error or ns.plot:
            raise CliError("--case simulates the cases given; drop the grid's options and --plot")
        return _simulate_cases(plan, ns.case, ns.out)
    offsets = _offsets(ns.offsets)
    errors = [tuple(e) for e in ns.start_error] if ns.start_error else [(0.0, 0.0)]
    if not all(math.isfinite(v) for e in errors for v in e):
        raise CliError(f"start errors must be finite, got {errors}")
    grid = ns.ground_stiffness or ns.start_error
    records, results = [], []
    for ground in _grounds(ns):
        for err in errors:
            results = [simulate(plan, d, ground=ground, start_error=err) for d in offsets]
            if grid:
                print(
                    f"\nground stiffness {ground.stiffness:g} m g/l0, damping {ground.damping:g}; "
                    f"start apex off by {err[0]:+g} l0, {err[1]:+g} sqrt(g l0)"
                )
            print(format_table(results))
            stiffness = None if ground.rigid else ground.stiffness  # null: rigid
            records += [
                {**r.record(), "ground_stiffness": stiffness, "ground_damping": ground.damping}
                for r in results
            ]
    if ns.out:
        out = records if grid else [r.record() for r in results]
        Path(ns.out).write_text(json.dumps(out, indent=1))
        print(f"results -> {ns.out}")
    if ns.plot:
        from ..core.plotting import plot_simulation

        plot_simulation({plan.method: (plan, results)}, ns.plot)
        print(f"plot -> {ns.plot}")
    return 0


def cmd_compare(ns) -> int:
    """Plan a robust and a minimum-effort step, test both on 11 disturbances."""
    from ..core.config import PlannerConfig
    from ..core.plotting import plot_plan, plot_simulation
    from ..core.simulate import simulate_many

    out = Path(ns.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = {}
    for method in ("robust", "min_effort"):
        plan = plan_or_fail(PlannerConfig(method=method), tuple(ns.start), tuple(ns.goal))
        plan.save(out / f"{method}_plan.json")
        results = simulate_many(plan)
        s = plan.solver
        print(f"\n{method}: solved in {s.wall_time:.3f} s ({s.iterations} iterations)")
        print(format_table(results))
        runs[method] = (plan, results)
    plot_plan(runs["robust"][0], out / "robust_plan.png")
    plot_simulation(runs, out / "simulation.png", title=f"{ns.start} -> {ns.goal}")
    print(f"\nplans, {out / 'robust_plan.png'} and {out / 'simulation.png'} written")
    return 0
