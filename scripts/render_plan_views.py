"""Render what RViz shows of a real answer: start the planner node (its own
process, loopback DDS), ask one wide step, take its latched plan_markers and
plan_path, and draw them headless (tools/view_render.py).

    .venv/bin/python scripts/render_plan_views.py [--out docs/results/plan_views.png]
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="docs/results/plan_views.png")
    parser.add_argument("--domain", type=int, default=77)
    ns = parser.parse_args()

    from aslip_planner_ros.tools.closed_loop import node_command
    from aslip_planner_ros.tools.localhost_dds import apply_loopback_env

    env = apply_loopback_env(ns.domain)
    log = tempfile.NamedTemporaryFile("w", suffix=".log", delete=False)
    planner = subprocess.Popen(
        node_command("planner_node", {"autostart": True}),
        env={**os.environ, **env},
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        return _render(Path(ns.out), log.name)
    finally:
        planner.terminate()
        planner.wait(timeout=30)


def _render(out: Path, log: str) -> int:
    import rclpy
    from aslip_planner_interfaces.msg import ApexState
    from aslip_planner_interfaces.srv import PlanStep
    from nav_msgs.msg import Path as PathMsg
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from visualization_msgs.msg import MarkerArray

    from aslip_planner_ros.tools.view_render import render_views

    rclpy.init()
    node = rclpy.create_node("aslip_render_views")
    latched = QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    )
    got = {}
    node.create_subscription(MarkerArray, "plan_markers", lambda m: got.update(markers=m), latched)
    node.create_subscription(PathMsg, "plan_path", lambda m: got.update(path=m), latched)
    client = node.create_client(PlanStep, "plan")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    try:
        if not client.wait_for_service(timeout_sec=60):
            print(f"no plan service: see {log}", file=sys.stderr)
            return 1
        v = math.sqrt(9.81)
        start, goal = ApexState(height=1.0, speed=0.9 * v), ApexState(height=1.15, speed=1.5 * v)
        start.header.stamp.sec = 1
        start.header.frame_id = goal.header.frame_id = "odom"
        start.leg_setpoint = start.leg_setpoint_rate = math.nan
        deadline = time.monotonic() + 300  # autostart warms every solver up first
        while True:
            future = client.call_async(PlanStep.Request(start=[start], goal=[goal]))
            while not future.done():
                time.sleep(0.05)
            res = future.result()
            if res.error_code == PlanStep.Response.SUCCESS or time.monotonic() > deadline:
                break
            time.sleep(1.0)  # INACTIVE while the warm-up runs
        if res.error_code != PlanStep.Response.SUCCESS:
            print(f"plan failed: {res.message}", file=sys.stderr)
            return 1
        while ("markers" not in got or "path" not in got) and time.monotonic() < deadline:
            time.sleep(0.05)
        out.parent.mkdir(parents=True, exist_ok=True)
        title = "plan_markers, plan_path: 1.0 m, 2.8 m/s -> 1.15 m, 4.7 m/s (white: nominal)"
        render_views(got["markers"], got["path"], out, title)
        counts = f"{len(got['markers'].markers)} markers, {len(got['path'].poses)} poses"
        print(f"wrote {out} ({counts})")
        return 0
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
