"""The repository as a colcon workspace's source: a plain `colcon build` finds
both packages (the repository root is no package, so colcon's crawl reaches
aslip_planner_ros/ and aslip_planner_interfaces/ beside each other), builds the
interface package with rosidl and installs the three nodes where `ros2 run`
looks (lib/aslip_planner_ros/). The ROS install underneath is the test
environment's own prefix (the PyPI wheels), standing in for /opt/ros/jazzy."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .ros_harness import domain_for_tests

pytestmark = pytest.mark.ros  # needs ROS 2: pytest -m "not ros" runs the core alone

pytest.importorskip("colcon_core")
pytest.importorskip("rclpy")

REPO = Path(__file__).resolve().parents[2]
PREFIX = Path(sys.prefix)
SKIP = shutil.ignore_patterns(
    ".git", ".venv", "build", "install", "log", "demo_output", "__pycache__", "*.egg-info"
)
NODES = ("planner_node", "simulator_node", "recorder_node")


def _underlay_env() -> dict:
    """What sourcing a ROS install's setup script gives: its prefix on the
    ament and CMake search paths."""
    env = dict(os.environ)
    env["AMENT_PREFIX_PATH"] = str(PREFIX)
    env["CMAKE_PREFIX_PATH"] = str(PREFIX)
    env["PATH"] = f"{PREFIX / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    return env


def _sourced(ws: Path, env: dict) -> dict:
    """The environment after `. install/setup.sh` in the workspace."""
    out = subprocess.run(
        ["sh", "-c", ". ./install/setup.sh && env -0"],
        cwd=ws,
        env=env,
        capture_output=True,
        check=True,
    )
    pairs = (item.split("=", 1) for item in out.stdout.decode().split("\0") if "=" in item)
    return dict(pairs)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    ws = tmp_path_factory.mktemp("ws")
    shutil.copytree(REPO, ws / "src" / "aslip_planner_ros", ignore=SKIP)
    env = _underlay_env()
    build = subprocess.run(
        ["colcon", "build"], cwd=ws, env=env, capture_output=True, text=True, timeout=600
    )
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    return ws, _sourced(ws, env), build.stdout


def test_plain_colcon_build_finds_and_builds_both_packages(workspace):
    ws, _, log = workspace
    assert "Finished <<< aslip_planner_interfaces" in log
    assert "Finished <<< aslip_planner_ros" in log
    # The interface package comes first: aslip_planner_ros depends on it.
    assert log.index("Finished <<< aslip_planner_interfaces") < log.index(
        "Starting >>> aslip_planner_ros"
    )
    for node in NODES:
        exe = ws / "install" / "aslip_planner_ros" / "lib" / "aslip_planner_ros" / node
        assert exe.is_file() and os.access(exe, os.X_OK), exe
    share = ws / "install" / "aslip_planner_interfaces" / "share" / "aslip_planner_interfaces"
    assert (share / "srv" / "PlanStep.srv").is_file()
    assert (share / "action" / "PlanStep.action").is_file()
    # What the launch file finds under share/, and the example for controllers.
    own = ws / "install" / "aslip_planner_ros" / "share" / "aslip_planner_ros"
    for path in ("config/planner.yaml", "launch/planner.launch.py", "examples/leg_controller.py"):
        assert (own / path).is_file(), path


def test_installed_types_import_from_the_workspace(workspace):
    ws, env, _ = workspace
    code = (
        "import aslip_planner_interfaces.srv as s, aslip_planner_interfaces.action as a;"
        "print(s.__file__); print(s.PlanStep.Response.INACTIVE, a.PlanStep.Result.CANCELED)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ws, env=env, capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    path, codes = out.stdout.split("\n")[:2]
    assert path.startswith(str(ws / "install")), path
    assert codes.split() == ["11", "12"]


def test_installed_planner_node_starts_and_exits_cleanly(workspace, tmp_path):
    ws, env, _ = workspace
    from aslip_planner_ros.tools.localhost_dds import loopback_env

    env = {**env, **loopback_env(domain_for_tests(40), tmp_path)}
    exe = ws / "install" / "aslip_planner_ros" / "lib" / "aslip_planner_ros" / "planner_node"
    log = tmp_path / "planner.log"
    with open(log, "w") as fh:
        proc = subprocess.Popen([str(exe)], env=env, stdout=fh, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 60
    while "unconfigured" not in log.read_text() and time.monotonic() < deadline:
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=20) == 0, log.read_text()
    text = log.read_text()
    assert "unconfigured" in text and "Traceback" not in text, text
