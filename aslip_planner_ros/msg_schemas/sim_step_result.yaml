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
  ground_height: {meaning: "height of the step's foothold in the world: the sum of the ground offsets so far (terrain changes and bumps)", units: m}
  goal_height: {meaning: "goal apex height asked for at this step (the schedule's); the plan's own goal is planner.step_goal_height", units: m}
  goal_speed: {meaning: goal forward speed asked for at this step, units: m/s}
  success: {meaning: whether the next apex was reached, units: "-"}
  reason: {meaning: "the simulation outcome (core.simulate.REASONS) or planning_failed", units: "-"}
  apex_height: {meaning: apex reached, above the ground (NaN when none), units: m}
  apex_speed: {meaning: forward speed at it, units: m/s}
  apex_height_error: {meaning: "reached minus the plan's goal apex height (planner.step_goal_height: the goal, or the intermediate apex of a split)", units: m}
  apex_speed_error: {meaning: reached minus the plan's goal forward speed, units: m/s}
  peak_leg_force: {meaning: "largest leg force of the simulated stance (dense samples)", units: N}
  min_leg_length: {meaning: shortest body-to-foot distance of the simulated stance, units: m}
  max_compression: {meaning: largest spring compression of the simulated stance, units: m}
  latency: {meaning: the plan call as the simulator saw it, units: s}
  late: {meaning: "clocked runs: no new plan was in force at this step's touchdown, and no answer had come by then (one the join dropped, join_handover, had: not late)", units: "-"}
  ran_prepared: {meaning: "clocked runs: no answer was in force at the apex, and the step ran the planner's prepared_step (the step prepared after the plan in force) from it (simulator parameter run_prepared)", units: "-"}
  plan_arrival: {meaning: "clocked runs: robot time since the apex at which the answer took over (NaN: it never did in this step)", units: s}
  plan_rest_until: {meaning: "clocked runs: robot time since the apex until which the new plan's set point rests at its start state; an answer in force by then takes over without a jump (NaN: none, or it never moves)", units: s}
  deadline: {meaning: "clocked runs: robot time since the apex of the touchdown that happened", units: s}
  setpoint_jump: {meaning: "the new plan's leg set point minus the one the actuator followed, at the handover", units: m}
  setpoint_rate_jump: {meaning: the same for the set point's rate, units: m/s}
  join_duration: {meaning: "clocked runs: how long the set point took to join the new plan's from the one followed, ended before the new plan's earliest touchdown (0: switched at once, a jump; simulator parameter join_handover)", units: s}
  join_peak_accel: {meaning: "clocked runs: largest |set-point acceleration| over the join (inf: a jump; NaN: no handover)", units: m/s^2}
  join_within_limit: {meaning: "clocked runs: the join kept the set point's acceleration within the actuator's limit (the simulated leg's accel_limit)", units: "-"}
  error_code: {meaning: the planner's answer (PlanStep constants), units: "-"}
  planner_message: {meaning: the planner's message, units: "-"}
  planner: {meaning: the planner's statistics (PlanStatistics), units: "-"}
