name: plan_path
kind: topic
type: nav_msgs/msg/Path
node: aslip_planner
direction: publishes
qos: {reliability: reliable, durability: transient_local, depth: 1}
meaning: "The nominal case's body path of an answered plan, in the frame of plan_markers; each pose stamped with the time the body passes there."
fields:
  header.stamp: {meaning: stamp of the start apex the plan was made from, units: s}
  header.frame_id: {meaning: "the request's frame, map where it named none", units: "-"}
  poses[].header.stamp: {meaning: "start apex stamp + the time since it", units: s}
  poses[].pose.position.x: {meaning: forward of the start apex, units: m}
  poses[].pose.position.z: {meaning: above the ground the robot expects, units: m}
