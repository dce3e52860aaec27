name: apex_state
kind: topic
type: nav_msgs/msg/Odometry
node: aslip_planner
direction: subscribes
qos: {reliability: reliable, durability: volatile, depth: 10}
meaning: The robot's state at the flight apex it is in; the time origin of the next plan.
fields:
  header.stamp: {meaning: time of the apex; plans are stamped with it, units: s}
  header.frame_id: {meaning: odometry frame (x forward, z up), units: "-"}
  pose.pose.position.z: {meaning: apex height above the ground expected under the next step, units: m}
  twist.twist.linear.x: {meaning: forward speed, units: m/s}
  twist.twist.linear.z: {meaning: "vertical speed; must be ~0 (|vz| <= apex_vz_tolerance)", units: m/s}
errors: [NO_STATE, INVALID_STATE]
