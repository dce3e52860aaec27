# IPOPT progress of a plan call (feedback of the PlanStep action).

uint32 solves                 # IPOPT solves started in this call (seeds, warm and cold attempts)
uint32 iteration              # iteration of the solve in progress
float64 objective             # its objective value (nondimensional)
float64 constraint_violation  # its largest constraint violation (nondimensional)
float64 elapsed               # since the call was accepted [s]
