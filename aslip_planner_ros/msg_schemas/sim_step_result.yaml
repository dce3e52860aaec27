name: sim/step_result
kind: topic
type: diagnostic_msgs/msg/DiagnosticArray
node: aslip_simulator
direction: publishes
qos: {reliability: reliable, durability: volatile, depth: 10}
meaning: "One status 'aslip_simulator: step' per simulated step; level ERROR at a fall."
fields:
  values step: {meaning: step index from 0, units: "-"}
  values offset_m: {meaning: ground offset of the step (positive = higher than expected), units: m}
  values success / reason: {meaning: "whether the next apex was reached, and why not (see core.simulate.REASONS)", units: "-"}
  values apex_height_error_m: {meaning: reached minus goal apex height, units: m}
  values apex_speed_error_mps: {meaning: reached minus goal forward speed, units: m/s}
  values latency_s / service_s: {meaning: time from the plan call to the plan messages / to the service answer, units: s}
  values planner: {meaning: the plan service's answer, units: "-"}
