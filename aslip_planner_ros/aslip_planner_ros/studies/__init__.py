"""Studies and long runs built on the core and the tools: the paper's
experiment and report, the disturbance study, gait-library builds, the soak and
mixed-ground closed loops."""
