"""Start nodes as real processes on a loopback-only domain of the test run's own."""

from __future__ import annotations

import os
import subprocess
import time

from aslip_planner_ros.ros.closed_loop import node_command
from aslip_planner_ros.ros.localhost_dds import apply_loopback_env


def domain_for_tests(salt: int = 0) -> int:
    return 1 + (os.getpid() * 7 + salt) % 100


def start_node(name: str, params: dict, log_path) -> subprocess.Popen:
    log = open(log_path, "w")
    return subprocess.Popen(
        node_command(name, params), env=dict(os.environ), stdout=log, stderr=subprocess.STDOUT
    )


def stop(proc: subprocess.Popen) -> int:
    if proc.poll() is None:
        proc.send_signal(2)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def init_client(domain: int):
    apply_loopback_env(domain)
    import rclpy

    rclpy.init()
    return rclpy


def wait_until(pred, timeout=20.0, step=0.05):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(step)
    return False
