# One simulated step of the closed loop (simulator node, topic sim/step_result).

std_msgs/Header header        # stamp = the apex the step started from

uint32 step
float64 ground_offset         # ground height error of this step [m]; + = higher than expected
float64 ground_height         # this step's foothold in the world: the sum of the offsets so far [m]
float64 goal_height           # goal asked for at this step [m] (the planner may take several steps)
float64 goal_speed            # [m/s]
bool success
string reason                 # simulation outcome (apex, fell_in_stance, ...) or planning_failed

float64 apex_height           # apex reached, above the ground [m] (NaN when none)
float64 apex_speed            # [m/s]
float64 apex_height_error     # reached - the plan's goal (planner.step_goal_height) [m]
float64 apex_speed_error      # [m/s]

float64 peak_leg_force        # simulated stance (dense): largest leg force [N]
float64 min_leg_length        # shortest body-to-foot distance [m]
float64 max_compression       # largest spring compression [m]

float64 latency               # simulator: plan call until both trajectories arrived [s]
# Clocked runs (simulator parameter clock: clocked), robot time since the apex [s]:
bool late                     # no new plan was in force at touchdown (an answer the join dropped that came before it: not late)
bool ran_prepared             # no answer in force at the apex: the step ran the planner's prepared_step from it
float64 plan_arrival          # when the answer was in force (NaN: it never was in this step)
float64 plan_rest_until       # the new plan's set point rests at its start state until then (NaN: none)
float64 deadline              # the touchdown that happened
float64 setpoint_jump         # new plan's set point minus the one followed, at the handover [m]
float64 setpoint_rate_jump    # the same for its rate [m/s]
float64 join_duration         # how long the set point took to join the new plan's from the one followed (0: at once, a jump) [s]
float64 join_peak_accel       # largest |set-point acceleration| over the join [m/s^2] (inf: a jump; NaN: no handover)
bool join_within_limit        # the join kept the set point's acceleration within the actuator's limit
uint16 error_code             # the planner's answer (PlanStep.Response constants)
string planner_message        # the planner's message for people
PlanStatistics planner
