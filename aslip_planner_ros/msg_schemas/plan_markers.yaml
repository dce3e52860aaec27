name: plan_markers
kind: topic
type: visualization_msgs/msg/MarkerArray
node: aslip_planner
direction: publishes
qos: {reliability: reliable, durability: transient_local, depth: 1}
meaning: "Every case of an answered plan, for RViz or Foxglove (rviz/aslip_plan.rviz, foxglove/aslip_plan_layout.json): a DELETEALL, then per case (id = its index, 0 the nominal) its body path in flight and stance, the body at touchdown and lift-off, the foot contact, the leg at touchdown, its ground and the goal apex it reaches. Frame: the request's start apex frame ('' = map); x forward from the start apex, z up from the ground the robot expects, y = 0."
fields:
  markers[].header.frame_id: {meaning: "the request's frame, map where it named none", units: "-"}
  markers[].header.stamp: {meaning: stamp of the start apex the plan was made from, units: s}
  markers[].ns: {meaning: "body_path | touchdown | liftoff | foot | leg_at_touchdown | ground | goal_apex", units: "-"}
  markers[].id: {meaning: case index (0 = nominal), units: "-"}
  markers[].points: {meaning: "positions in the frame", units: m}
