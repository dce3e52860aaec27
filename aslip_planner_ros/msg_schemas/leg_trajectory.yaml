name: leg_trajectory
kind: topic
type: trajectory_msgs/msg/JointTrajectory
node: aslip_planner
direction: publishes
qos: {reliability: reliable, durability: transient_local, depth: 1}
meaning: "Both joints of an answered plan on one time base, for a joint_trajectory_controller (config/leg_trajectory_controller.yaml): the set point and the touchdown angle, positions and velocities at every point (the set point's breaks, the schedule's samples, and a point beside each end of the schedule); the controller's cubic spline through them is the plan's. Ends at rest."
fields:
  header.stamp: {meaning: stamp of the start apex the plan was made from, units: s}
  joint_names: {meaning: "[setpoint_joint, touchdown_joint] (parameters; default leg_setpoint, leg_touchdown_angle)", units: "-"}
  points[].time_from_start: {meaning: time since the apex, strictly increasing, units: s}
  points[].positions[0]: {meaning: set-point length r0, units: m}
  points[].positions[1]: {meaning: "leg angle to hold at touchdown (touchdown_angle_convention); held from the schedule's last time on", units: rad}
  points[].velocities[0]: {meaning: r0', units: m/s}
  points[].velocities[1]: {meaning: rate of the touchdown angle (0 where held), units: rad/s}
