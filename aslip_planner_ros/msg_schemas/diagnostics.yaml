name: /diagnostics
kind: topic
type: diagnostic_msgs/msg/DiagnosticArray
node: aslip_planner
direction: publishes
qos: {reliability: reliable, durability: volatile, depth: 10}
meaning: "Solver statistics, at diagnostics_rate (also while inactive) and after every plan call. Status name 'NODE: solver', NODE the node's fully qualified name ('/aslip_planner: solver'); level (node.health) OK, WARN while a planner failure or a fallback plan is among the last 20 planner answers, ERROR while the last 5 all failed; a caller's error (BUSY, INACTIVE, an invalid apex, stamp or frame, a cancel) leaves it as it is and is counted apart."
fields:
  status[].values active: {meaning: the node is in the lifecycle state active, units: "-"}
  status[].values busy: {meaning: a solve is running, units: "-"}
  status[].values plans_ok: {meaning: plan calls answered SUCCESS, units: "-"}
  status[].values plans_failed: {meaning: "plan calls the planner failed (INFEASIBLE, NOT_CONVERGED, TIMEOUT, INTERNAL, INVALID_PARAMETERS)", units: "-"}
  status[].values client_errors: {meaning: "plan calls answered with a caller's error (BUSY, INACTIVE, NO_STATE, NO_GOAL, INVALID_STATE, INVALID_GOAL, INVALID_STAMP, INVALID_FRAME, CANCELED)", units: "-"}
  status[].values recent_failures: {meaning: planner failures and fallback plans among the last 20 planner answers, units: "-"}
  status[].values status: {meaning: IPOPT return status of the last solve, units: "-"}
  status[].values solve_time: {meaning: final NLP solve time of the last plan, units: s}
  status[].values latency: {meaning: whole planning time of the last call (seeds included), units: s}
  status[].values iterations: {meaning: IPOPT iterations of the last plan, units: "-"}
  status[].values warm: {meaning: whether the last plan was warm-started, units: "-"}
  status[].values budget: {meaning: time budget of the last call (-1 = none), units: s}
  status[].values fallback: {meaning: "none, or the kind of fallback plan the last call published", units: "-"}
  status[].values robust: {meaning: whether the last plan is a robust plan, units: "-"}
  status[].values node_pid: {meaning: process id of the node (another node of its name is refused by it), units: "-"}
  status[].values prepared_steps: {meaning: steps solved ahead and ready (prepare_next; at most prepare_ahead), units: "-"}
  status[].values worker_pid: {meaning: process id of the solver process (0 when unconfigured), units: "-"}
  status[].values worker_restarts: {meaning: solver processes started after one ended, units: "-"}
