name: plan
kind: service
type: std_srvs/srv/Trigger
node: aslip_planner
direction: serves
meaning: Plan one step from the latest apex_state to the latest goal.
fields:
  response.success: {meaning: true when a plan was published (possibly a fallback, see message), units: "-"}
  response.message: {meaning: "on success 'method=... solve_time=...s latency=...s iterations=... warm=true|false hessian=lbfgs|exact status=... fallback=none|min_effort|library apex_stamp_ns=...' (hessian: of the solve that converged; apex_stamp_ns: stamp of the apex_state planned from; a caller that just published a new apex checks it, since a call can overtake the topic); a fallback plan's message starts with 'TIMEOUT: <reason>; fallback=KIND (not robust) '; on failure an error code word, a colon, and the reason", units: "-"}
errors:
  NO_STATE: no apex_state received yet
  NO_GOAL: no goal received yet
  INVALID_STATE: apex_state is non-finite, not an apex, or outside the accepted heights (0.75-2.0 l0) and speeds (0-3 sqrt(g l0))
  INVALID_GOAL: the same for goal
  INVALID_PARAMETERS: the node's parameters do not form a valid planner configuration
  INFEASIBLE: the solver found the step infeasible
  NOT_CONVERGED: the solver stopped without converging (iteration limit, numerical trouble)
  TIMEOUT: the robust plan was not ready within the time budget (parameter time_budget) or the solve ran past solve_time_limit; with parameter fallback other than none, a flagged fallback plan is published and success is true
  BUSY: another plan is being solved; call again (the node answers at once, it does not queue)
  INTERNAL: the solver worker failed; it is restarted for the next call
