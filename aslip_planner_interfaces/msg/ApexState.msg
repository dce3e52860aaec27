# An apex of the running gait (the top of a flight phase), in SI units.
#
# header.stamp     the apex time: the time origin of a plan made from this apex.
# header.frame_id  the frame the forward speed is measured in: one of the planner's
#                  parameter apex_frames (default "map", "odom", or empty = none given).

std_msgs/Header header

float64 height             # apex height above the ground the robot expects next [m]
float64 speed              # forward (x) speed [m/s]
float64 vertical_speed     # [m/s]; an apex has |vertical_speed| <= the planner's apex_vz_tolerance

# The actuator at the apex. With both finite the planner plans from this leg
# state, so its set point continues the one the actuator follows (parameter
# plan_from_leg_state); NaN = not known: the step chooses its own (periodic).
float64 leg_setpoint       # set-point length r0 [m]
float64 leg_setpoint_rate  # its rate r0' [m/s]
