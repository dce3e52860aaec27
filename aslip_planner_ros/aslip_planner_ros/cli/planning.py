"""`aslip plan` and `aslip plan-sequence`: one step, or steps to a goal beyond one."""

from __future__ import annotations

from pathlib import Path

from ..errors import EXIT_INPUT, EXIT_SOLVER, CliError
from .options import config_args, config_of, plan_or_fail


def add_commands(sub) -> None:
    p = sub.add_parser("plan", help="plan one step from an apex to the next")
    p.add_argument("--start", type=float, nargs=2, required=True, metavar=("H", "V"))
    p.add_argument("--goal", type=float, nargs=2, required=True, metavar=("H", "V"))
    p.add_argument("--out", required=True, help="plan file (JSON)")
    p.add_argument("--plot", help="PNG of state, set point and leg force")
    p.add_argument(
        "--leg", type=float, nargs=2, metavar=("R0", "DR0"), help="start leg state (default free)"
    )
    config_args(p)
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
    config_args(p)
    p.set_defaults(func=cmd_plan_sequence)


def cmd_plan(ns) -> int:
    cfg = config_of(ns)
    plan = plan_or_fail(cfg, tuple(ns.start), tuple(ns.goal), tuple(ns.leg) if ns.leg else None)
    plan.save(ns.out)
    s = plan.solver
    print(
        f"{plan.method}: {s.status} in {s.iterations} iterations, {s.wall_time:.3f} s, "
        f"max constraint violation {s.constraint_violation:.1e} -> {ns.out}"
    )
    print(gait_line(plan.gait["worst"]))
    print(cases_table(plan))
    if ns.plot:
        from ..core.plotting import plot_plan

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
    """Steps from start to goal through intermediate apexes (core.solve.sequence)."""
    from ..core.simulate import simulate_many
    from ..core.solve.sequence import StepBounds, plan_sequence, steps_needed
    from ..core.solve.solver import PlanningError

    cfg = config_of(ns)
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
