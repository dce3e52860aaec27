name: plan
kind: service
type: aslip_planner_interfaces/srv/PlanStep
node: aslip_planner
direction: serves
meaning: "Plan one step, apex to apex, and publish it on setpoint_trajectory and touchdown_schedule. One plan is solved at a time: a call during a solve is answered BUSY at once (not queued). Answered INACTIVE unless the node is in the lifecycle state active."
fields:
  request.start: {meaning: "the start apex (at most one element); empty = the latest apex_state message", units: "see ApexState"}
  request.goal: {meaning: "the goal apex; empty = the latest goal message", units: "see ApexState"}
  request.method: {meaning: "robust | min_effort; empty = parameter method", units: "-"}
  request.time_budget: {meaning: "budget of the whole call (at most one element); 0 = the touchdown deadline (none when the start carries no leg state), negative = none; empty = parameter time_budget", units: s}
  request.fallback: {meaning: "none | min_effort | library: what to answer when the robust plan is not ready within the budget; empty = parameter fallback", units: "-"}
  response.error_code: {meaning: "SUCCESS (0) or one of the named constants below", units: "-"}
  response.message: {meaning: "for people; starts with the code's name", units: "-"}
  response.apex_stamp: {meaning: stamp of the start apex planned from (the plan's time origin), units: s}
  response.setpoint: {meaning: "the set-point trajectory, as published on setpoint_trajectory (no points without a plan)", units: "see setpoint_trajectory"}
  response.touchdown: {meaning: "the touchdown schedule, as published on touchdown_schedule", units: "see touchdown_schedule"}
  response.statistics.method: {meaning: "method of the plan returned", units: "-"}
  response.statistics.fallback: {meaning: "empty for the plan asked for; min_effort or library when a fallback stood in (not robust)", units: "-"}
  response.statistics.robust: {meaning: "the plan is robust to the ground-height errors it was planned for", units: "-"}
  response.statistics.start_leg: {meaning: "free (the plan chose the leg state at the apex) | given (it starts from the start's leg state: continuous) | reset (one was given but no plan starts from it; this one starts from a free leg, so the set point jumps)", units: "-"}
  response.statistics.warm_start: {meaning: "solved from a gait-library entry", units: "-"}
  response.statistics.hessian: {meaning: "exact | lbfgs: IPOPT Hessian of the final NLP; none: the Newton corrector (no IPOPT run)", units: "-"}
  response.statistics.solver_status: {meaning: "IPOPT return status of the final NLP (a Newton correction: Feasible_Point_Found)", units: "-"}
  response.statistics.iterations: {meaning: "IPOPT iterations of the final NLP (hessian none: Newton steps)", units: "-"}
  response.statistics.solve_time: {meaning: "wall time of the final NLP's solve (IPOPT or the Newton corrector)", units: s}
  response.statistics.latency: {meaning: "the whole call inside the node (seeds, solves, read-out)", units: s}
  response.statistics.time_budget: {meaning: "budget the call ran under; negative = none", units: s}
  response.statistics.constraint_violation: {meaning: largest constraint violation of the final NLP, units: "nondimensional"}
  response.statistics.peak_leg_force: {meaning: "largest axial leg force in stance, worst over the plan's cases; NaN without a plan", units: N}
  response.statistics.min_leg_length: {meaning: "shortest body-to-foot distance in stance, worst over the cases (the crouch)", units: m}
  response.statistics.max_compression: {meaning: "largest spring compression (set point minus leg length), worst over the cases", units: m}
  response.statistics.steps_to_goal: {meaning: "1: the plan reaches the goal; n > 1: the goal is beyond one step, the plan reaches the first of n intermediate apexes; 0: no plan", units: "-"}
  response.statistics.step_goal_height: {meaning: "apex height this plan reaches (the goal's unless steps_to_goal > 1)", units: m}
  response.statistics.step_goal_speed: {meaning: "apex speed this plan reaches", units: m/s}
errors:
  NO_STATE: no start in the request and no apex_state received yet
  NO_GOAL: no goal in the request and no goal received yet
  INVALID_STATE: the start is non-finite, not an apex, or outside the accepted heights (0.75-2.0 l0) and speeds (0-3 sqrt(g l0))
  INVALID_GOAL: the same for the goal
  INVALID_PARAMETERS: the node's parameters, or the request's method, fallback or time_budget, are not valid
  INFEASIBLE: the solver found the step infeasible
  NOT_CONVERGED: the solver stopped without converging (iteration limit, numerical trouble)
  TIMEOUT: "the robust plan was not ready within the time budget or the solve ran past solve_time_limit; with a fallback other than none, the fallback plan is answered (SUCCESS, statistics.fallback set)"
  BUSY: another plan is being solved; call again
  INTERNAL: the solver process failed; a new one is started for the next call
  INACTIVE: the node is not active (configure and activate it through its lifecycle services)
  CANCELED: "the action goal was canceled (plan_step), or the node is shutting down (SIGINT/SIGTERM during a solve: the solve is stopped and the call answered before the process exits)"
  INVALID_STAMP: "the start's header.stamp is 0; it must be the apex time (the plan's time origin)"
  INVALID_FRAME: "the start's or the goal's header.frame_id is not one of the planner's apex_frames (default map, odom, empty)"
