"""Shared fixtures: plans are solved once per test session (they take ~0.1-1 s)."""

from aslip_planner_ros.core.nlp.threads import one_thread_per_solver

# Single-threaded linear algebra, as in the planner node's solver worker, so a
# plan solved here and one solved by a node are the same to the last bit.
one_thread_per_solver()

import pytest  # noqa: E402

from aslip_planner_ros.core.config import PlannerConfig  # noqa: E402
from aslip_planner_ros.core.solve.solver import plan_step  # noqa: E402

# The steady gait the acceptance tests use: apex height 1.1 l0, speed 1.0 sqrt(g l0).
STEADY = ((1.1, 1.0), (1.1, 1.0))


@pytest.fixture(scope="session")
def robust_plan():
    return plan_step(PlannerConfig(method="robust"), *STEADY)


@pytest.fixture(scope="session")
def min_effort_plan():
    return plan_step(PlannerConfig(method="min_effort"), *STEADY)


@pytest.fixture(scope="session")
def robust_cubic_plan():
    return plan_step(PlannerConfig(method="robust", linking="cubic"), *STEADY)
