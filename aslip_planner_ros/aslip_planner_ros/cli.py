"""`aslip`: plan, simulate and study ASLIP running steps (nondimensional units).

Exit status: 0 success, 2 bad input, 3 the solver did not converge.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import EXIT_INPUT, EXIT_SOLVER, CliError


def _config_args(p: argparse.ArgumentParser) -> None:
    from .core.cases import CASE_SETS, CaseSetOptions
    from .core.config import COLLOCATION_SCHEMES, DEFAULT_OFFSETS, METHODS, PlannerConfig
    from .core.setpoint import LINKING_METHODS

    p.add_argument("--method", choices=METHODS, default="robust")
    p.add_argument(
        "--disturbances",
        type=float,
        nargs="+",
        default=list(DEFAULT_OFFSETS),
        metavar="D",
        help="ground-height errors of the robust cases [l0]",
    )
    d = CaseSetOptions()
    c = p.add_argument_group("disturbance cases beyond ground height (core.cases)")
    c.add_argument(
        "--case-set",
        choices=CASE_SETS,
        default="height",
        help="height: the paper's; height+impedance: and soft ground; all: and start-speed errors",
    )
    c.add_argument(
        "--ground-stiffness-ratios",
        type=float,
        nargs="+",
        default=list(d.ground_stiffness_ratios),
        metavar="R",
        help="soft-ground cases: ground stiffness / leg stiffness",
    )
    c.add_argument(
        "--ground-damping-ratio",
        type=float,
        default=d.ground_damping_ratio,
        metavar="R",
        help="ground damping / leg damping",
    )
    c.add_argument(
        "--speed-errors",
        type=float,
        nargs="+",
        default=list(d.speed_errors),
        metavar="DV",
        help="start-speed error cases [sqrt(g l0)]",
    )
    p.add_argument("--linking", choices=LINKING_METHODS, default="linear")
    p.add_argument(
        "--nodes", type=int, nargs=3, default=[12, 24, 12], metavar=("DESCENT", "STANCE", "ASCENT")
    )
    p.add_argument("--collocation", choices=COLLOCATION_SCHEMES, default="hermite_simpson")
    p.add_argument("--control-points", type=int, default=PlannerConfig.control_points)
    g = p.add_argument_group("gait limits (core.gait; 0 = none)")
    g.add_argument("--max-leg-force", type=float, default=0.0, metavar="F", help="[m g]")
    g.add_argument("--min-leg-length", type=float, default=0.0, metavar="L", help="[l0]")
    g.add_argument("--max-compression", type=float, default=0.0, metavar="C", help="[l0]")
    g.add_argument(
        "--apex-leg-length", type=float, default=0.0, metavar="L", help="preferred r0 at the apex"
    )


def _config(ns):
    from .core.config import config_from

    try:
        return config_from(vars(ns))
    except ValueError as exc:
        raise CliError(str(exc)) from None


def _plan(cfg, start, goal, leg=None):
    from .core.solver import PlanningError, plan_step

    try:
        return plan_step(cfg, start, goal, leg=leg)
    except PlanningError as exc:
        status = EXIT_INPUT if exc.code.startswith("INVALID") else EXIT_SOLVER
        raise CliError(f"{exc.code}: {exc}", status) from None


def cmd_plan(ns) -> int:
    cfg = _config(ns)
    plan = _plan(cfg, tuple(ns.start), tuple(ns.goal), tuple(ns.leg) if ns.leg else None)
    plan.save(ns.out)
    s = plan.solver
    print(
        f"{plan.method}: {s.status} in {s.iterations} iterations, {s.wall_time:.3f} s, "
        f"max constraint violation {s.constraint_violation:.1e} -> {ns.out}"
    )
    print(gait_line(plan.gait["worst"]))
    print(cases_table(plan))
    if ns.plot:
        from .core.plotting import plot_plan

        plot_plan(plan, ns.plot)
        print(f"plot -> {ns.plot}")
    return 0


def cases_table(plan) -> str:
    """One line per case: its spec and its goal error in the plan itself."""
    lines = [f"{len(plan.cases)} cases (goal error in the plan: end apex minus goal)"]
    for i, (c, (eh, ev)) in enumerate(zip(plan.cases, plan.goal_errors())):
        lines.append(f"  {i:2d} {c.case.label():<52} height {eh:+.1e} speed {ev:+.1e}")
    return "\n".join(lines)


def gait_line(figures: dict) -> str:
    return (
        f"gait (worst case): peak leg force {figures['peak_leg_force']:.2f} m g, "
        f"shortest leg {figures['min_leg_length']:.3f} l0, "
        f"largest compression {figures['max_compression']:.3f} l0"
    )


def cmd_plan_sequence(ns) -> int:
    """Steps from start to goal through intermediate apexes (core.sequence)."""
    from .core.sequence import StepBounds, plan_sequence, steps_needed
    from .core.simulate import simulate_many
    from .core.solver import PlanningError

    cfg = _config(ns)
    bounds = StepBounds(*ns.step_bounds)
    try:
        bounds.validate()
    except ValueError as exc:
        raise CliError(str(exc)) from None
    start, goal = tuple(ns.start), tuple(ns.goal)
    print(
        f"{start} -> {goal}: at least {steps_needed(start, goal, bounds)} steps "
        f"(bounds {bounds.height} l0, {bounds.speed} sqrt(g l0) per step), {cfg.method}",
        flush=True,
    )
    print(
        f"{'step':>4} {'from H':>7} {'from V':>7} {'to H':>7} {'to V':>7} {'solve s':>8} "
        f"{'force':>6} {'leg':>6} {'start':>6} {'worst apex err':>15} {'sim':>6}"
    )
    out = Path(ns.out_dir) if ns.out_dir else None
    if out:
        out.mkdir(parents=True, exist_ok=True)
    rows = []

    def show(plan):
        sims = simulate_many(plan)
        ok = [r for r in sims if r.success]
        err = max((max(abs(r.apex_height_error), abs(r.apex_speed_error)) for r in ok), default=0)
        w = plan.gait["worst"]
        k = len(rows)
        rows.append(plan)
        print(
            f"{k:>4} {plan.start[0]:7.3f} {plan.start[1]:7.3f} {plan.goal[0]:7.3f} "
            f"{plan.goal[1]:7.3f} {plan.solver.wall_time:8.3f} {w['peak_leg_force']:6.2f} "
            f"{w['min_leg_length']:6.3f} {plan.start_leg:>6} {err:15.2e} "
            f"{len(ok):>3}/{len(sims)}",
            flush=True,
        )
        if out:
            plan.save(out / f"step_{k:02d}.json")

    try:
        plan_sequence(
            cfg, start, goal, leg=tuple(ns.leg) if ns.leg else None, bounds=bounds, progress=show
        )
    except PlanningError as exc:
        status = EXIT_INPUT if exc.code.startswith("INVALID") else EXIT_SOLVER
        raise CliError(f"{exc.code} at step {len(rows)}: {exc}", status) from None
    print(
        f"{len(rows)} steps; force [m g] and shortest leg [l0] worst over the cases; sim = "
        "runs of each plan on 11 ground offsets in [-0.1, 0.1] that reached its apex"
    )
    if out:
        print(f"plans -> {out}/step_NN.json")
    return 0


def _load_plan(path):
    from .core.plan import Plan, PlanFileError

    try:
        return Plan.load(path)
    except PlanFileError as exc:
        raise CliError(str(exc)) from None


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

    from .core.simulate import default_offsets

    if values is None:
        return default_offsets()
    if not all(math.isfinite(v) and abs(v) < 0.5 for v in values):
        raise CliError(f"offsets must be finite with |offset| < 0.5, got {values}")
    return list(values)


def _grounds(ns) -> list:
    """The grounds to simulate on: rigid, or one per --ground-stiffness."""
    import math

    from .core.model import Ground

    if not ns.ground_stiffness:
        return [Ground()]
    grounds = [Ground(k, ns.ground_damping) for k in ns.ground_stiffness]
    for g in grounds:
        try:
            g.validate()
        except ValueError as exc:
            raise CliError(str(exc)) from None
    return [Ground() if math.isinf(g.stiffness) else g for g in grounds]


def cmd_simulate(ns) -> int:
    import math

    from .core.simulate import simulate

    plan = _load_plan(ns.plan)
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
        from .core.plotting import plot_simulation

        plot_simulation({plan.method: (plan, results)}, ns.plot)
        print(f"plot -> {ns.plot}")
    return 0


def cmd_compare(ns) -> int:
    """Plan a robust and a minimum-effort step, test both on 11 disturbances."""
    from .core.config import PlannerConfig
    from .core.plotting import plot_plan, plot_simulation
    from .core.simulate import simulate_many

    out = Path(ns.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = {}
    for method in ("robust", "min_effort"):
        plan = _plan(PlannerConfig(method=method), tuple(ns.start), tuple(ns.goal))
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


def _ros_command(module: str, name: str):
    def run(ns):
        import importlib

        try:
            mod = importlib.import_module(f".tools.{module}", __package__)
        except ImportError as exc:
            raise CliError(f"this command needs the ROS extra (rclpy, rosbags): {exc}") from None
        return getattr(mod, name)(ns)

    return run


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="aslip", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("plan", help="plan one step from an apex to the next")
    p.add_argument("--start", type=float, nargs=2, required=True, metavar=("H", "V"))
    p.add_argument("--goal", type=float, nargs=2, required=True, metavar=("H", "V"))
    p.add_argument("--out", required=True, help="plan file (JSON)")
    p.add_argument("--plot", help="PNG of state, set point and leg force")
    p.add_argument(
        "--leg", type=float, nargs=2, metavar=("R0", "DR0"), help="start leg state (default free)"
    )
    _config_args(p)
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser(
        "plan-sequence",
        help="plan from an apex to a goal beyond one step, through intermediate apexes",
    )
    p.add_argument("--start", type=float, nargs=2, required=True, metavar=("H", "V"))
    p.add_argument("--goal", type=float, nargs=2, required=True, metavar=("H", "V"))
    p.add_argument(
        "--step-bounds",
        type=float,
        nargs=2,
        default=[0.15, 0.6],
        metavar=("DH", "DV"),
        help="largest change per step of apex height [l0] and speed [sqrt(g l0)]",
    )
    p.add_argument("--leg", type=float, nargs=2, metavar=("R0", "DR0"), help="start leg state")
    p.add_argument("--out-dir", help="write each step's plan file there")
    _config_args(p)
    p.set_defaults(func=cmd_plan_sequence)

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
    p.add_argument("--out", help="results file (JSON)")
    p.add_argument("--plot")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("compare", help="plan both ways and compare them in simulation")
    p.add_argument("--start", type=float, nargs=2, default=[1.1, 1.0], metavar=("H", "V"))
    p.add_argument("--goal", type=float, nargs=2, default=[1.1, 1.0], metavar=("H", "V"))
    p.add_argument("--out-dir", default="demo_output")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("closed-loop", help="planner, simulator and recorder over loopback DDS")
    p.add_argument("--method", choices=("robust", "min_effort"), default="robust")
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--disturbance", type=float, default=0.1, help="ground uniform in +-D [m]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out-dir", default="demo_output/closed_loop")
    p.add_argument(
        "--clock",
        choices=("clocked", "waiting"),
        default="clocked",
        help="clocked: the robot's time runs on while the planner works (default); "
        "waiting: the simulation waits for each plan",
    )
    p.add_argument(
        "--rate-factor", type=float, default=1.0, help="clocked: robot seconds per wall second"
    )
    p.add_argument(
        "--prepare",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="planner prepare_next: plan each next step a step ahead",
    )
    p.add_argument(
        "--cpu-hog", type=int, default=0, metavar="N", help="busy processes loading the machine"
    )
    p.add_argument(
        "--time-budget",
        type=float,
        default=None,
        help="planner time_budget [s] (0 = the touchdown deadline; -1: none; default: 0 "
        "clocked, -1 waiting)",
    )
    p.add_argument("--fallback", choices=("none", "min_effort", "library"), default="none")
    p.add_argument("--timeout", type=float, default=900.0, help="[s] for the whole run")
    p.add_argument("--library", help="gait library for warm-started plans")
    p.add_argument(
        "--domain", type=int, help="ROS_DOMAIN_ID of the run (default: one picked per run)"
    )
    from .world.terrain import KINDS

    p.add_argument("--terrain", choices=KINDS, default="flat", help="ground profile (SI)")
    p.add_argument(
        "--terrain-args",
        type=float,
        nargs="+",
        metavar="A",
        help="stairs: RISE_m TREAD_m COUNT; ramp: SLOPE RUN_m; mixed: RISE_m TREAD_m SLOPE",
    )
    p.add_argument("--terrain-file", help="terrain profile: rows x_m height_m")
    p.add_argument(
        "--goal-schedule",
        type=float,
        nargs="+",
        metavar="X",
        help="triples STEPS HEIGHT_m SPEED_mps, each goal held for its steps",
    )
    p.add_argument("--max-leg-force", type=float, default=0.0, help="[m g]; 0 = none")
    p.add_argument("--min-leg-length", type=float, default=0.0, help="[l0]; 0 = none")
    p.add_argument("--apex-leg-length", type=float, default=0.0, help="[l0]; 0 = none")
    from .core.cases import CASE_SETS

    p.add_argument("--case-set", choices=CASE_SETS, default="height", help="planner's cases")
    p.add_argument(
        "--ground-stiffness",
        type=float,
        nargs="+",
        metavar="K",
        help="true ground stiffness per step, cycled [m g/l0]; 0 = rigid (default: rigid)",
    )
    p.add_argument("--ground-damping", type=float, default=0.0, help="[m sqrt(g/l0)]")
    p.set_defaults(func=_ros_command("closed_loop", "cmd_closed_loop"))

    p = sub.add_parser("bag-report", help="per-step apex errors, falls and solve times of a bag")
    p.add_argument("bag")
    p.add_argument("--plot", help="PNG (default: next to the bag)")
    p.set_defaults(func=_ros_command("bag_report", "cmd_bag_report"))

    from .studies import experiment, library_build

    experiment.add_commands(sub)
    library_build.add_commands(sub)
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    ns = ap.parse_args(argv)
    try:
        return ns.func(ns)
    except CliError as exc:
        print(f"aslip: error: {exc}", file=sys.stderr)
        return exc.status
    except KeyboardInterrupt:
        print("aslip: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
