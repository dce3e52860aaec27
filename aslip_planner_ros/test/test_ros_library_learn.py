"""A planner node that learns: every plan it solves cold goes into its gait
library file, written atomically, and is a warm start for the next request.
Against the real node process, killed with SIGKILL at the end."""

from __future__ import annotations

import math
import signal

import pytest

pytestmark = pytest.mark.ros  # needs ROS 2: pytest -m "not ros" runs the core alone

rclpy = pytest.importorskip("rclpy")

from aslip_planner_ros.core.config import PlannerConfig  # noqa: E402
from aslip_planner_ros.core.solve.library import GaitLibrary  # noqa: E402

from .ros_harness import (  # noqa: E402
    PlannerClient,
    code_name,
    domain_for_tests,
    init_client,
    start_node,
    wait_until,
)

V = math.sqrt(9.81)


def test_cold_plans_fill_the_library_and_survive_a_kill(tmp_path):
    path = tmp_path / "learned.npz"
    init_client(domain_for_tests(5))
    params = {"library": str(path), "library_learn": True, "time_budget": -1.0}
    params = {**params, "autostart": True}
    proc = start_node("planner_node", params, tmp_path / "planner.log")
    client = PlannerClient("aslip_learn_client")
    try:
        assert client.plan.wait_for_service(timeout_sec=30)

        def ask(start, goal, stamp):
            apex = client.apex
            res = client.call(apex(start[0], start[1] * V, stamp), apex(goal[0], goal[1] * V))
            assert code_name(res) == "SUCCESS", res.message
            return res.statistics

        first = ask((1.1, 1.0), (1.12, 1.05), 1_000_000_000)
        assert not first.warm_start
        assert wait_until(path.exists, timeout=20), (tmp_path / "planner.log").read_text()
        lib = GaitLibrary.load(path)
        assert len(lib) == 1 and lib.serves(PlannerConfig())
        assert lib.keys[0].tolist() == pytest.approx([1.1, 1.0, 1.12, 1.05])
        # A nearby request now starts from the learned solution.
        second = ask((1.105, 1.0), (1.12, 1.05), 2_000_000_000)
        assert second.warm_start
        # A third, cold request, then SIGKILL while the node may be writing.
        ask((1.2, 0.8), (1.15, 0.9), 3_000_000_000)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        kept = GaitLibrary.load(path)  # never a torn file: the old one or the new one
        assert len(kept) in (1, 2)
        assert kept.keys[0].tolist() == pytest.approx([1.1, 1.0, 1.12, 1.05])
    finally:
        if proc.poll() is None:
            proc.kill()
        client.close()
        rclpy.try_shutdown()
