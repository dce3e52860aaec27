name: goal
kind: topic
type: aslip_planner_interfaces/msg/ApexState
node: aslip_planner
direction: subscribes
qos: {reliability: reliable, durability: volatile, depth: 10}
meaning: The desired next apex, when a PlanStep request names none.
fields:
  header.frame_id: {meaning: "one of the planner's apex_frames (default map, odom, or empty; anything else: INVALID_FRAME); the stamp is not used", units: "-"}
  height: {meaning: desired apex height above the ground of the step, units: m}
  speed: {meaning: desired forward speed, units: m/s}
  vertical_speed: {meaning: "must be ~0 (an apex)", units: m/s}
errors: [NO_GOAL, INVALID_GOAL, INVALID_FRAME]
