"""Planner node `aslip_planner` (the `planner_node` executable): the node is
node/planner/ (server.PlannerNode, one module per part); this module is its
entry point and keeps the names it had."""

from __future__ import annotations

from .planner.answers import ANSWER_MARGIN_S, Answer, prepared_key  # noqa: F401
from .planner.server import PlannerNode, main  # noqa: F401

if __name__ == "__main__":
    main()
