# One simulated step of the closed loop (simulator node, topic sim/step_result).

std_msgs/Header header        # stamp = the apex the step started from

uint32 step
float64 ground_offset         # ground height error of this step [m]; + = higher than expected
bool success
string reason                 # simulation outcome (apex, fell_in_stance, ...) or planning_failed

float64 apex_height           # apex reached, above the ground [m] (NaN when none)
float64 apex_speed            # [m/s]
float64 apex_height_error     # reached - goal [m]
float64 apex_speed_error      # [m/s]

float64 latency               # simulator: plan call until both trajectories arrived [s]
uint16 error_code             # the planner's answer (PlanStep.Response constants)
string planner_message        # the planner's message for people
PlanStatistics planner
