name: touchdown_schedule
kind: topic
type: trajectory_msgs/msg/JointTrajectory
node: aslip_planner
direction: publishes
qos: {reliability: reliable, durability: transient_local, depth: 1}
meaning: "Leg angle to hold at touchdown, as a function of time since the apex (a swing-leg retraction policy); interpolate linearly, hold the end values outside."
fields:
  header.stamp: {meaning: stamp of the start apex the plan was made from, units: s}
  joint_names: {meaning: "[leg_touchdown_angle]", units: "-"}
  points[].time_from_start: {meaning: time since the apex at which the angle applies, units: s}
  points[].positions[0]: {meaning: "leg angle from the downward vertical, positive with the foot ahead of the body (sagittal plane, x forward)", units: rad}
