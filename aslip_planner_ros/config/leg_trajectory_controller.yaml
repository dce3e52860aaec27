# A joint_trajectory_controller (ros2_controllers, Jazzy) that runs the
# planner's leg_trajectory: both joints, the leg's set-point length and its
# touchdown angle, on one time base. Load it with the robot's
# controller_manager and remap the planner's topic to the controller's:
#
#   ros2 run aslip_planner_ros planner_node --ros-args \
#     -r leg_trajectory:=/leg_trajectory_controller/joint_trajectory
#
# The joint names are the planner's parameters setpoint_joint and
# touchdown_joint (defaults below); name the robot's joints there. The leg
# angle's command matters in flight only: at contact the robot's own stance
# logic takes the hip (the plan holds the angle from the last touchdown time).
controller_manager:
  ros__parameters:
    update_rate: 500  # [Hz]
    leg_trajectory_controller:
      type: joint_trajectory_controller/JointTrajectoryController

leg_trajectory_controller:
  ros__parameters:
    joints: [leg_setpoint, leg_touchdown_angle]
    command_interfaces: [position, velocity]
    state_interfaces: [position, velocity]
    # Each leg_trajectory names both joints, ends at rest and is stamped with
    # its apex: the controller's defaults for these hold.
    allow_partial_joints_goal: false
    allow_nonzero_velocity_at_trajectory_end: false
    interpolation_method: splines  # cubic through positions and velocities: the plan's set point
    open_loop_control: false
