"""`aslip`: plan, simulate and study ASLIP running steps (nondimensional units).

Exit status: 0 success, 2 bad input, 3 the solver did not converge.

One module per command group (planning, simulation, loops, studies,
library), each with its add_commands(sub); options shared by them in options.
"""

from __future__ import annotations

import argparse
import sys

from ..errors import CliError
from . import library, loops, planning, simulation, studies

GROUPS = (planning, simulation, loops, studies, library)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="aslip", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    for group in GROUPS:
        group.add_commands(sub)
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
