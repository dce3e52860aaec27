name: prepared_step
kind: topic
type: aslip_planner_interfaces/msg/PreparedStep
node: aslip_planner
direction: publishes
qos: {reliability: reliable, durability: transient_local, depth: 1}
meaning: "The step after the last answered one, published as soon as it is solved (prepare_next): a controller whose next apex brings no answer (late, or lost on the way) runs it from that apex when follows is the apex_stamp of the plan it runs and the apex is within the tolerances of start, until an answer takes over. Robust plans only (a stand-in is never prepared)."
fields:
  header.stamp: {meaning: "predicted time of the apex it starts from: follows plus the nominal case's step", units: s}
  header.frame_id: {meaning: the frame of the answered request's start, units: "-"}
  follows: {meaning: apex_stamp of the answer this step comes after, units: s}
  start.height: {meaning: the apex it starts from as the answer predicts it (height above the ground expected next), units: m}
  start.speed: {meaning: forward speed at that apex, units: m/s}
  start.leg_setpoint: {meaning: "the set point the answer holds at that apex, where this step's set point starts", units: m}
  start.leg_setpoint_rate: {meaning: its rate (0 with the apex hold), units: m/s}
  goal.height: {meaning: the goal apex it plans to, units: m}
  goal.speed: {meaning: its forward speed, units: m/s}
  height_tolerance: {meaning: "run it only from an apex within this of start.height (0.05 l0)", units: m}
  speed_tolerance: {meaning: "and within this of start.speed (0.05 sqrt(g l0))", units: m/s}
  setpoint: {meaning: "the set point as in setpoint_trajectory, header.stamp 0: times from the apex it is run from", units: "-"}
  setpoint.points[].time_from_start: {meaning: time since the apex it is run from, units: s}
  touchdown: {meaning: "the touchdown schedule as in touchdown_schedule, times from that apex", units: "-"}
  statistics.source: {meaning: "prepared", units: "-"}
  statistics.steps_to_goal: {meaning: "steps it takes to the goal; above 1, it plans to statistics.step_goal_height / step_goal_speed", units: "-"}
