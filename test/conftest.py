"""Shared fixtures: plans are solved once per test session (they take ~0.1-1 s)."""

import pytest

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.solver import plan_step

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
