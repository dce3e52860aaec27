name: sim/step_result
kind: topic
type: aslip_planner_interfaces/msg/StepResult
node: aslip_simulator
direction: publishes
qos: {reliability: reliable, durability: volatile, depth: 10}
meaning: One message per simulated step, also when planning failed (reason planning_failed).
fields:
  header.stamp: {meaning: the apex the step started from, units: s}
  step: {meaning: step index from 0, units: "-"}
  ground_offset: {meaning: ground height error of the step (positive = higher than expected), units: m}
  success: {meaning: whether the next apex was reached, units: "-"}
  reason: {meaning: "the simulation outcome (core.simulate.REASONS) or planning_failed", units: "-"}
  apex_height: {meaning: apex reached, above the ground (NaN when none), units: m}
  apex_speed: {meaning: forward speed at it, units: m/s}
  apex_height_error: {meaning: reached minus goal apex height, units: m}
  apex_speed_error: {meaning: reached minus goal forward speed, units: m/s}
  latency: {meaning: the plan call as the simulator saw it, units: s}
  error_code: {meaning: the planner's answer (PlanStep constants), units: "-"}
  planner_message: {meaning: the planner's message, units: "-"}
  planner: {meaning: the planner's statistics (PlanStatistics), units: "-"}
