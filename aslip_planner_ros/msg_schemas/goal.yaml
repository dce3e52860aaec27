name: goal
kind: topic
type: nav_msgs/msg/Odometry
node: aslip_planner
direction: subscribes
qos: {reliability: reliable, durability: volatile, depth: 10}
meaning: The desired next apex.
fields:
  pose.pose.position.z: {meaning: desired apex height above the ground of the step, units: m}
  twist.twist.linear.x: {meaning: desired forward speed, units: m/s}
  twist.twist.linear.z: {meaning: "must be ~0 (an apex)", units: m/s}
errors: [NO_GOAL, INVALID_GOAL]
