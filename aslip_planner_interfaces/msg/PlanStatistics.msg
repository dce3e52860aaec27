# How a plan was made (PlanStep response and result, StepResult).

string method                 # method of the plan returned: robust | min_effort ("" = no plan)
string fallback               # "" = the plan asked for; min_effort | library = a stand-in (not robust)
bool robust                   # method is robust and the plan is not a fallback
string start_leg              # free (the plan chose the leg state at the start apex) | given (it
                              # starts from the request's: continuous) | reset (one was given, no
                              # plan started from it, this one starts from a free leg: a jump)
bool warm_start               # solved from a gait-library entry
string hessian                # exact | lbfgs (IPOPT Hessian of the final NLP)
string solver_status          # IPOPT return status of the final NLP
uint32 iterations             # IPOPT iterations of the final NLP
float64 solve_time            # IPOPT wall time of the final NLP [s]
float64 latency               # the whole call inside the planner node [s]
float64 time_budget           # budget the call ran under [s]; negative = none
float64 constraint_violation  # largest constraint violation of the final NLP (nondimensional)
