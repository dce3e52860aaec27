name: plan_step
kind: action
type: aslip_planner_interfaces/action/PlanStep
node: aslip_planner
direction: serves
meaning: "The plan service as an action, for callers that cannot block: the same goal and result fields and error codes as plan, IPOPT progress as feedback, cancelable (the solve stops at its next iteration; the result is CANCELED and nothing is published). A goal counts against the one-solve-at-a-time rule like a call (BUSY)."
fields:
  goal.start: {meaning: as request.start of plan, units: "see ApexState"}
  goal.goal: {meaning: as request.goal of plan, units: "see ApexState"}
  result.error_code: {meaning: as response.error_code of plan, units: "-"}
  result.statistics: {meaning: as response.statistics of plan, units: "-"}
  feedback.progress.solves: {meaning: "IPOPT solves started in this call (seeds, warm and cold attempts)", units: "-"}
  feedback.progress.iteration: {meaning: iteration of the solve in progress, units: "-"}
  feedback.progress.objective: {meaning: its objective value, units: nondimensional}
  feedback.progress.constraint_violation: {meaning: its largest constraint violation, units: nondimensional}
  feedback.progress.elapsed: {meaning: since the goal was accepted, units: s}
errors: [the codes of plan]
