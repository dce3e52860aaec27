# An apex of the running gait (the top of a flight phase), in SI units.
#
# header.stamp     the apex time: the time origin of a plan made from this apex.
# header.frame_id  the frame the forward speed is measured in: "map", or empty.

std_msgs/Header header

float64 height             # apex height above the ground the robot expects next [m]
float64 speed              # forward (x) speed [m/s]
float64 vertical_speed     # [m/s]; an apex has |vertical_speed| <= the planner's apex_vz_tolerance

# The leg at the apex (NaN = not known). The planner plans a periodic leg and
# does not use them yet; they are carried for callers that track the leg state.
float64 leg_setpoint       # set-point length r0 [m]
float64 leg_setpoint_rate  # its rate r0' [m/s]
