"""Options and helpers shared by the command groups."""

from __future__ import annotations

import argparse

from ..errors import EXIT_INPUT, EXIT_SOLVER, CliError


def config_args(p: argparse.ArgumentParser) -> None:
    """A flag for every core option (core.options.OPTIONS: --name-with-dashes),
    in its help group; the earlier names as aliases."""
    from ..core.options import OPTION_ALIASES, OPTIONS

    aliases = {new: old for old, new in OPTION_ALIASES.items()}
    groups = {}
    for opt in OPTIONS:
        if opt.group not in groups:
            groups[opt.group] = p if opt.group == "plan" else p.add_argument_group(opt.group)
        flags = [f"--{opt.name.replace('_', '-')}"]
        text = opt.description()
        if opt.name in aliases:  # the name before 0.9
            flags.append(f"--{aliases[opt.name].replace('_', '-')}")
            text += f" ({flags[1]}: an alias)"
        kw = {"dest": opt.name, "default": opt.default, "help": text, "metavar": opt.metavar}
        if opt.choices:
            kw["choices"] = opt.choices
        if isinstance(opt.default, tuple):
            kw.update(type=opt.element_type, nargs=opt.size or "+", default=list(opt.default))
        else:
            kw["type"] = type(opt.default)
        groups[opt.group].add_argument(*flags, **kw)


def config_of(ns):
    """The PlannerConfig of the parsed options (core.options.config_from);
    CliError if it does not fit."""
    from ..core.options import config_from

    try:
        return config_from(vars(ns))
    except ValueError as exc:
        raise CliError(str(exc)) from None


def plan_or_fail(cfg, start, goal, leg=None):
    """solver.plan_step, its PlanningError a CliError with the exit status of its code."""
    from ..core.solve.solver import PlanningError, plan_step

    try:
        return plan_step(cfg, start, goal, leg=leg)
    except PlanningError as exc:
        status = EXIT_INPUT if exc.code.startswith("INVALID") else EXIT_SOLVER
        raise CliError(f"{exc.code}: {exc}", status) from None


def load_plan(path):
    from ..core.plan import Plan, PlanFileError

    try:
        return Plan.load(path)
    except PlanFileError as exc:
        raise CliError(str(exc)) from None
