"""The simulator node `aslip_simulator`, by part (server.SimulatorNode composes them)."""
