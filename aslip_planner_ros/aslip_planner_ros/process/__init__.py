"""The solver process (no ROS): the child that runs the solves (child), its
supervisor in the parent (supervisor.SolverWorker), the typed messages
between them (protocol), and a warm one in reserve (pair.SolverPair). The
planner node owns one SolverPair; bench scripts use SolverWorker directly."""
