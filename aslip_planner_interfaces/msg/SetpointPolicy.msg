# The stance feedback of a policy plan (method robust_feedback), beside its
# set point (setpoint_trajectory: the feed-forward r0, r0', a_ff). A
# controller applies it from its own leg sensor, in stance:
#
#   r0'' = a_ff(t) + K(tau) (r - r_td) + D(tau) r'
#
# tau [s] the time since touchdown, r [m] the leg length it senses (hip to
# foot), r_td that length at touchdown, r' [m/s] its rate; r0'' = a_ff(t) in
# flight. It integrates r0'' into its set point, which starts the step at the
# plan's (r0, r0') and, after lift-off, keeps the offset stance gave it
# (growing at its rate) until the next plan takes over. An empty policy
# (no gains) is the open-loop plan: the set point alone.

std_msgs/Header header         # stamp: the plan's start apex (as setpoint_trajectory's); frame as the request's
string sensed                  # what r is: leg_length (the only one so far); empty without a policy

# The gains as Bernstein polynomials in tau / span, held at their end values
# beyond span: exact, in SI.
float64 span                   # [s]
float64[] stiffness_coefficients   # K's [1/s^2]
float64[] damping_coefficients     # D's [1/s]

# The same gains sampled, for a controller that interpolates (linearly, held
# beyond the last sample).
float64[] gain_times           # tau [s]
float64[] stiffness_gain       # K(tau) [1/s^2]
float64[] damping_gain         # D(tau) [1/s]

# What the leg senses in the nominal case's stance (rigid ground at the
# expected height), for a controller to compare with its own sensing.
float64[] nominal_times        # [s] from the start apex
float64[] nominal_leg_length   # r [m]
float64[] nominal_leg_rate     # r' [m/s]
