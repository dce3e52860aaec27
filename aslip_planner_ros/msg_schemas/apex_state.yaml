name: apex_state
kind: topic
type: aslip_planner_interfaces/msg/ApexState
node: aslip_planner
direction: subscribes
qos: {reliability: reliable, durability: volatile, depth: 10}
meaning: "The robot's state at the flight apex it is in: the start of a plan when a PlanStep request names none. (The simulator publishes it at every apex.)"
fields:
  header.stamp: {meaning: "time of the apex; the plan's time origin (its trajectories are stamped with it); 0 is refused (INVALID_STAMP)", units: s}
  header.frame_id: {meaning: "frame of the forward speed: one of the planner's apex_frames (default map, odom, or empty; anything else: INVALID_FRAME)", units: "-"}
  height: {meaning: apex height above the ground expected under the next step, units: m}
  speed: {meaning: forward speed, units: m/s}
  vertical_speed: {meaning: "must be ~0 (|vz| <= parameter apex_vz_tolerance)", units: m/s}
  leg_setpoint: {meaning: "the actuator's set point r0 at the apex; with its rate finite, the plan starts from them (continuity; parameter plan_from_leg_state); NaN = not known, the step chooses", units: m}
  leg_setpoint_rate: {meaning: "its rate r0' (NaN = not known)", units: m/s}
errors: [NO_STATE, INVALID_STATE, INVALID_STAMP, INVALID_FRAME]
