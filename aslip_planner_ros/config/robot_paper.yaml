# The paper's robot (Table I) in SI, for a 1 m leg and a 1 kg body: the
# planner's and the simulator's defaults, written out. A robot of its own is
# a copy of this file with its own values, given after planner.yaml:
#   ros2 run aslip_planner_ros planner_node --ros-args \
#     --params-file planner.yaml --params-file robot_paper.yaml
# (ros2 launch: params_file:=...; both nodes take the same group, so the
# simulator runs the same leg.) Every value is SI; 0 (or [0.0, 0.0]) leaves a
# value to the parameters before the group (leg_length, mass, gravity in SI;
# stiffness, damping, accel_limit nondimensional).
/**:
  ros__parameters:
    robot:
      leg_length: 1.0                 # l0: the longest set point [m]
      mass: 1.0                       # [kg]
      gravity: 9.81                   # [m/s^2]
      stiffness: 196.2                # leg spring [N/m] (20 m g / l0)
      damping: 2.787562               # leg damper [N s/m] (0.89 m sqrt(g / l0))
      setpoint_range: [0.5, 1.0]      # shortest and longest set point [m]
      setpoint_rate_limit: 0.0        # |r0'| [m/s]; 0 = none (the paper has none)
      setpoint_accel_limit: 49.05     # |r0''| [m/s^2] (5 g)
      apex_height_range: [0.75, 2.0]  # apex heights a request may name [m]
      apex_speed_range: [0.0, 9.396276]  # apex speeds a request may name [m/s] (3 sqrt(g l0))
