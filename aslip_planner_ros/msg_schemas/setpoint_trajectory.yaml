name: setpoint_trajectory
kind: topic
type: trajectory_msgs/msg/JointTrajectory
node: aslip_planner
direction: publishes
qos: {reliability: reliable, durability: transient_local, depth: 1}
meaning: The leg set point of the latest plan, over the whole step.
fields:
  header.stamp: {meaning: stamp of the start apex the plan was made from, units: s}
  joint_names: {meaning: "[leg_setpoint]", units: "-"}
  points[].time_from_start: {meaning: time since the apex, units: s}
  points[].positions[0]: {meaning: set-point length r0, units: m}
  points[].velocities[0]: {meaning: set-point speed r0', units: m/s}
  points[].accelerations[0]: {meaning: "set-point acceleration r0''; linear between points (points include every break of the plan's profile)", units: m/s^2}
