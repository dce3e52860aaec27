"""Memory of the planner over changes of the problem's shape.

A participant on the domain cannot grow the planner's memory by asking for
new NLP structures: `control_points` (like every parameter that shapes the
NLP) changes only while the node is unconfigured, and each configure starts a
new solver process. This runs the real node (its own process, loopback DDS,
warm_up off) through --cycles of deactivate, cleanup, a new control_points
(19, 20, 21, 22 in turn), configure, activate and one robust call (which
builds that NLP in the solver process), and prints after each cycle the RSS
of the node and of its children [MB]; finally the first and last figures and
the largest. Also checks that the same change is refused while active.

    python bench/structure_memory.py [--cycles 20]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

from aslip_planner_ros.core.model import Units
from aslip_planner_ros.tools.closed_loop import free_domain, node_command
from aslip_planner_ros.tools.localhost_dds import apply_loopback_env, loopback_env

SHAPES = (19, 20, 21, 22)


def rss_mb(pid: int) -> tuple:
    """(node, children) resident memory [MB]."""
    proc = psutil.Process(pid)
    kids = sum(c.memory_info().rss for c in proc.children(recursive=True))
    return proc.memory_info().rss / 1e6, kids / 1e6


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=20)
    ns = ap.parse_args()
    domain = free_domain()
    folder = Path(tempfile.mkdtemp(prefix="aslip_mem_"))
    env = loopback_env(domain, folder)
    apply_loopback_env(domain)
    import rclpy
    from aslip_planner_interfaces.srv import PlanStep
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    from aslip_planner_ros.node import convert
    from aslip_planner_ros.node.lifecycle_client import LifecycleClient

    log = open(folder / "planner.log", "w")
    params = {"warm_up": False, "prepare_next": False, "time_budget": -1.0}
    planner = subprocess.Popen(
        node_command("planner_node", params),
        env={**os.environ, **env},
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    from rclpy.executors import SingleThreadedExecutor

    from aslip_planner_ros.node.spinning import BackgroundSpinner

    rclpy.init()
    node = rclpy.create_node("aslip_memory_bench")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = BackgroundSpinner(executor).start()
    life = LifecycleClient(node, "aslip_planner")
    setp = node.create_client(SetParameters, "/aslip_planner/set_parameters")
    plan = node.create_client(PlanStep, "plan")

    def wait(future, timeout=300.0):
        end = time.monotonic() + timeout
        while not future.done() and time.monotonic() < end:
            time.sleep(0.01)
        if not future.done():
            raise SystemExit("no answer from the planner")
        return future.result()

    def set_points(n: int):
        msg = Parameter("control_points", value=n).to_parameter_msg()
        return wait(setp.call_async(SetParameters.Request(parameters=[msg]))).results[0]

    units = Units()
    apex = convert.apex_msg(1.1, 1.0, units, 5_000_000_000)
    goal = convert.apex_msg(1.1, 1.0, units, 0)
    try:
        life.wait(60.0)
        setp.wait_for_service(timeout_sec=30)
        life.bring_up()
        refused = set_points(21)
        verdict = "TAKEN" if refused.successful else f"refused ({refused.reason})"
        print(f"while active: control_points 21 {verdict}", flush=True)
        figures = []
        for k in range(ns.cycles):
            life.change("deactivate")
            life.change("cleanup")
            n = SHAPES[k % len(SHAPES)]
            assert set_points(n).successful
            life.bring_up()
            t0 = time.monotonic()
            answer = wait(plan.call_async(convert.plan_request(apex, goal)))
            node_mb, kids_mb = rss_mb(planner.pid)
            figures.append(node_mb + kids_mb)
            print(
                f"cycle {k + 1:2d}: control_points {n}, answer error_code {answer.error_code} "
                f"in {time.monotonic() - t0:.1f} s; RSS node {node_mb:.0f} MB + children "
                f"{kids_mb:.0f} MB",
                flush=True,
            )
        print(
            f"RSS node + children: first cycle {figures[0]:.0f} MB, last {figures[-1]:.0f} MB, "
            f"largest {max(figures):.0f} MB over {ns.cycles} cycles "
            f"(ratio last / first {figures[-1] / figures[0]:.2f})"
        )
    finally:
        planner.send_signal(2)
        try:
            planner.wait(timeout=15)
        except subprocess.TimeoutExpired:
            planner.kill()
        spinner.stop()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
