# A robot of its own (an example): a 0.9 m leg, a 12 kg body, a spring of
# 3000 N/m, an actuator of at most 2 m/s and 40 m/s^2. Its nondimensional
# leg (k l0 / (m g) = 22.9, b / (m sqrt(g / l0)) = 0.76, 4.1 g) differs from
# the paper's, so its plans are its own. Given after planner.yaml (see
# robot_paper.yaml).
/**:
  ros__parameters:
    robot:
      leg_length: 0.9                 # [m]
      mass: 12.0                      # [kg]
      gravity: 9.81                   # [m/s^2]
      stiffness: 3000.0               # [N/m]
      damping: 30.0                   # [N s/m]
      setpoint_range: [0.45, 0.9]     # [m]
      setpoint_rate_limit: 2.0        # [m/s]
      setpoint_accel_limit: 40.0      # [m/s^2]
      apex_height_range: [0.7, 1.5]   # [m]
      apex_speed_range: [0.0, 4.5]    # [m/s]
