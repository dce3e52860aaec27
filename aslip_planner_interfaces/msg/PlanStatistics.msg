# How a plan was made (PlanStep response and result, StepResult).

string method                 # method of the plan returned: robust | min_effort ("" = no plan)
string fallback               # "" = the plan asked for; min_effort | library = a stand-in (not robust)
bool robust                   # method is robust and the plan is not a fallback
# Where the answer came from (parameter prepare_next): prepared (the plan prepared a step
# ahead, from the apex and leg state the previous plan predicted: answered at once) |
# replanned (a prediction existed but the request missed it: solved for the request, warm
# from the latest solution) | planned (no prediction: solved for the request) | interim (the
# step prepared a step ahead, answered because no plan for the request was ready in time: a
# new goal, or an apex estimate off the prediction; step_goal_* say which goal it reaches,
# steps_to_goal is then at least 2) | fallback
string source
# The request's start minus the prediction (NaN = no prediction, or no leg state given):
float64 prediction_height_error   # [m]
float64 prediction_speed_error    # [m/s]
float64 prediction_leg_error      # leg set point [m]
string start_leg              # free (the plan chose the leg state at the start apex) | given (it
                              # starts from the request's: continuous) | reset (one was given, no
                              # plan started from it, this one starts from a free leg: a jump)
bool warm_start               # solved from a stored solution (a gait-library entry, a recent or a prepared
                              # step's): IPOPT started there, or Newton or chord steps from it (hessian
                              # none); false = solved cold, from the seed
string hessian                # exact | lbfgs (IPOPT Hessian of the final NLP) | none (Newton corrector, chord steps)
string solver_status          # IPOPT return status of the final NLP (a Newton correction: Feasible_Point_Found;
                              # chord steps from a prepared step's factorised matrix: Chord_Solved;
                              # Newton steps continued from a recent solution: Continuation_Solved)
uint32 iterations             # IPOPT iterations of the final NLP (hessian none: Newton or chord steps)
float64 solve_time            # wall time of the final NLP's solve (IPOPT or the corrector) [s]
float64 latency               # the whole call inside the planner node [s]
float64 time_budget           # budget the call ran under [s]; negative = none
float64 constraint_violation  # largest constraint violation of the final NLP (nondimensional)
# Gait figures of the plan, worst over its cases (core.gait; NaN = no plan):
float64 peak_leg_force        # largest axial leg force in stance [N]
float64 min_leg_length        # shortest body-to-foot distance in stance [m]
float64 max_compression       # largest spring compression r0 - r [m]
# Steps towards the goal (1 = this plan reaches it; 0 = no plan). n > 1: the goal is
# farther than one step goes, so this plan reaches the first of n intermediate apexes:
uint32 steps_to_goal
float64 step_goal_height      # apex height this plan reaches [m] (the goal's when steps_to_goal is 1)
float64 step_goal_speed       # apex speed this plan reaches [m/s]
