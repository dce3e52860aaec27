"""Planning a request: the strategy (solver: warm starts, deadlines, leg
resets, fallbacks), the Planner a caller owns (planner), gait libraries and
recent solutions to warm-start from (library, recent), goals beyond one step
(sequence), and the solver processes' thread settings (threads)."""
