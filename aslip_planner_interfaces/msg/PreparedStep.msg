# The step after the last answered one, solved a step ahead (planner topic
# prepared_step, latched): what a controller runs from its next apex when no
# answer has come for it by then (late, or lost on the way), until an answer
# takes over.
#
# A controller runs it at an apex when `follows` is the apex_stamp of the
# plan it is running (the step it continues) and its apex estimate is within
# the tolerances below of `start`; otherwise it is for another step and is
# left alone. Its times count from the apex it is run from. One that comes
# after that apex (the step the planner answered there) takes over until
# touchdown, as an answer does.

std_msgs/Header header          # stamp: the predicted time of that apex; frame_id as the answer's start

builtin_interfaces/Time follows # apex_stamp of the answer this step comes after
ApexState start                 # the apex it starts from, as the answer predicts it, with the leg state held there
ApexState goal                  # the apex it plans to
float64 height_tolerance        # run it only from an apex this close to start: height [m]
float64 speed_tolerance         # and forward speed [m/s] (the robust cases cover such a start)

trajectory_msgs/JointTrajectory setpoint   # as an answer's: times from the apex it is run from (header.stamp 0)
trajectory_msgs/JointTrajectory touchdown
SetpointPolicy policy           # as an answer's (empty: open loop)
PlanStatistics statistics       # source: prepared
