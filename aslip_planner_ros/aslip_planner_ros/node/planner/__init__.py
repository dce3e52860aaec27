"""The planner node `aslip_planner`, by part (server.PlannerNode composes them)."""
