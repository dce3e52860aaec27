name: sim/odom
kind: topic
type: nav_msgs/msg/Odometry
node: aslip_simulator
direction: publishes
qos: {reliability: reliable, durability: volatile, depth: 100}
meaning: Body state during the simulated step, at publish_rate in simulated time.
fields:
  header.stamp: {meaning: simulated time, units: s}
  pose.pose.position.x: {meaning: forward position since the first apex, units: m}
  pose.pose.position.z: {meaning: height above the ground of the current step, units: m}
  twist.twist.linear.x: {meaning: forward speed, units: m/s}
  twist.twist.linear.z: {meaning: vertical speed, units: m/s}
