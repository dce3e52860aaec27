"""Simulator node `aslip_simulator` (the `simulator_node` executable): the node
is node/simulator/ (server.SimulatorNode, one module per part); this module
is its entry point and keeps the names it had."""

from __future__ import annotations

from .simulator.parameters import EXIT_FALL, EXIT_OK, EXIT_PLAN, PARAMETERS  # noqa: F401
from .simulator.server import SimulatorNode, main  # noqa: F401

if __name__ == "__main__":
    main()
