"""A planner node that learns: every plan it solves cold goes into its gait
library file, written atomically, and is a warm start for the next request.
Against the real node process, killed with SIGKILL at the end."""

from __future__ import annotations

import math
import signal
import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from aslip_planner_ros.core.config import PlannerConfig  # noqa: E402
from aslip_planner_ros.core.library import GaitLibrary  # noqa: E402
from aslip_planner_ros.core.model import Units  # noqa: E402
from aslip_planner_ros.ros import convert  # noqa: E402
from aslip_planner_ros.ros.planner_node import STATE_QOS  # noqa: E402
from aslip_planner_ros.ros.spinning import BackgroundSpinner  # noqa: E402

from .ros_harness import domain_for_tests, init_client, start_node, wait_until  # noqa: E402

UNITS = Units()
V = math.sqrt(9.81)


def _call(client, timeout=60.0):
    future = client.call_async(Trigger.Request())
    done = threading.Event()
    future.add_done_callback(lambda _f: done.set())
    assert done.wait(timeout), "no answer"
    return future.result()


def test_cold_plans_fill_the_library_and_survive_a_kill(tmp_path):
    path = tmp_path / "learned.npz"
    init_client(domain_for_tests(5))
    params = {"library": str(path), "library_learn": True, "time_budget": -1.0}
    proc = start_node("planner_node", params, tmp_path / "planner.log")
    node = rclpy.create_node("aslip_learn_client")
    pub_state = node.create_publisher(Odometry, "apex_state", STATE_QOS)
    pub_goal = node.create_publisher(Odometry, "goal", STATE_QOS)
    plan = node.create_client(Trigger, "plan")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = BackgroundSpinner(executor).start()
    try:
        assert plan.wait_for_service(timeout_sec=30)
        for pub in (pub_state, pub_goal):
            assert wait_until(lambda p=pub: p.get_subscription_count() >= 1, timeout=30)

        def ask(start, goal, stamp):
            pub_goal.publish(convert.odometry_from_apex(*goal, UNITS, stamp))
            pub_state.publish(convert.odometry_from_apex(*start, UNITS, stamp))
            time.sleep(0.3)
            res = _call(plan)
            assert res.success and f"apex_stamp_ns={stamp}" in res.message, res.message
            return res.message

        first = ask((1.1, 1.0), (1.12, 1.05), 1_000_000_000)
        assert "warm=false" in first
        assert wait_until(path.exists, timeout=20), (tmp_path / "planner.log").read_text()
        lib = GaitLibrary.load(path)
        assert len(lib) == 1 and lib.serves(PlannerConfig())
        assert lib.keys[0].tolist() == pytest.approx([1.1, 1.0, 1.12, 1.05])
        # A nearby request now starts from the learned solution.
        second = ask((1.105, 1.0), (1.12, 1.05), 2_000_000_000)
        assert "warm=true" in second, second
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
        spinner.stop()
        node.destroy_node()
        rclpy.try_shutdown()
