"""Names: one namespace moves the whole loop, and every node's parameters
dump (what `ros2 param dump` asks) with a value for each."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.ros

pytest.importorskip("rclpy")
pytest.importorskip("rosbags")

from aslip_planner_ros.core.model import Units  # noqa: E402
from aslip_planner_ros.node.recorder_node import TOPICS  # noqa: E402
from aslip_planner_ros.tools.bag_report import loop_topic, read_bag, step_rows  # noqa: E402
from aslip_planner_ros.tools.closed_loop import node_command, run_closed_loop  # noqa: E402
from aslip_planner_ros.tools.localhost_dds import loopback_env  # noqa: E402

from .ros_harness import domain_for_tests, stop  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_a_robot_of_its_own_runs_the_whole_loop_under_one_namespace(tmp_path):
    """Planner, simulator and recorder started under /robot1 only, with
    config/robot_compact.yaml (0.9 m, 12 kg, 3000 N/m, 2 m/s, 40 m/s^2) given
    to the planner and the simulator alike: the steps run on bumps of up to
    0.05 l0 with apex errors under 1e-3 of the robot's own units, the figures
    in SI (forces of a 12 kg body), the set point within the robot's rate
    limit; the bag holds the loop's topics under /robot1 (none at the root)
    while /clock and /diagnostics stay absolute."""
    group = yaml.safe_load((ROOT / "config" / "robot_compact.yaml").read_text())
    robot = {f"robot.{k}": v for k, v in group["/**"]["ros__parameters"]["robot"].items()}
    sim = {"steps": 5, "bump_mode": "uniform", "bump_range": [-0.045, 0.045], "seed": 7}
    res = run_closed_loop(
        tmp_path / "run",
        dict(robot),
        {**sim, **robot},
        domain=domain_for_tests(80),
        timeout=400,
        namespace="robot1",
    )
    logs = "\n".join(f.read_text()[-1500:] for f in sorted(res.logs.glob("*.log")))
    assert res.exit_code == 0, logs
    assert len(res.steps) == 5 and all(s.success for s in res.steps)
    units = Units(0.9, 12.0, 9.81)
    assert max(abs(s.apex_height_error_m) for s in res.steps) < 1e-3 * units.leg_length
    assert max(abs(s.apex_speed_error_mps) for s in res.steps) < 1e-3 * units.speed
    contents = read_bag(res.bag)
    for topic in TOPICS:
        name = topic if topic.startswith("/") else f"/robot1/{topic}"
        assert contents.topics.get(name, 0) > 0, (name, contents.topics)
    assert not {t for t in contents.topics if loop_topic(t) != t and not t.startswith("/robot1/")}
    assert [r["step"] for r in step_rows(contents)] == [0, 1, 2, 3, 4]
    # The first apex where the simulator's defaults put it: 1.1 l0 of this robot.
    assert contents.apex_states[0][1].height == pytest.approx(0.99)
    # A 12 kg body: leg forces of some hundreds of newtons, not the paper's few.
    assert 100.0 < contents.steps[0].peak_leg_force < 2000.0
    for _stamp, msg in contents.setpoints:
        assert max(abs(p.velocities[0]) for p in msg.points) <= 2.0 + 1e-9


def test_loop_topic_strips_a_namespace_only():
    assert loop_topic("/robot1/apex_state") == "apex_state"
    assert loop_topic("/a/b/sim/odom") == "sim/odom"
    assert loop_topic("/sim/step_result") == "sim/step_result"
    assert loop_topic("/robot1/apex_state_estimate") == "/robot1/apex_state_estimate"
    assert loop_topic("/clock") == "/clock"


def test_every_node_dumps_every_parameter(tmp_path):
    """param_dump (ListParameters, then one GetParameters for all: what `ros2
    param dump` sends) answers a value for every listed parameter of the
    planner, the simulator and the recorder, started under a namespace; the
    file it writes is a params file of the three."""
    env = {**os.environ, **loopback_env(domain_for_tests(85), tmp_path)}
    nodes = {
        "planner_node": {},
        "simulator_node": {"steps": 1, "service_timeout": 60.0},
        "recorder_node": {"bag_path": str(tmp_path / "bag")},
    }
    procs = []
    try:
        for name, params in nodes.items():
            log = open(tmp_path / f"{name}.log", "w")
            cmd = node_command(name, params, namespace="/dump")
            procs.append(subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT))
        out = tmp_path / "dump.yaml"
        names = ["/dump/aslip_planner", "/dump/aslip_simulator", "dump/aslip_recorder"]
        cmd = [sys.executable, "-m", "aslip_planner_ros.node.param_dump", *names]
        done = subprocess.run(
            [*cmd, "--output", str(out), "--timeout", "30"],
            env=env,
            capture_output=True,
            text=True,
            timeout=180,
        )
        assert done.returncode == 0, done.stderr
        dumped = yaml.safe_load(out.read_text())
    finally:
        for proc in procs:
            stop(proc)
    assert set(dumped) == {"/dump/aslip_planner", "/dump/aslip_simulator", "/dump/aslip_recorder"}
    planner = dumped["/dump/aslip_planner"]["ros__parameters"]
    assert planner["method"] == "robust" and planner["gait_limits"]["max_leg_force"] == 0.0
    assert dumped["/dump/aslip_simulator"]["ros__parameters"]["steps"] == 1
    recorder = dumped["/dump/aslip_recorder"]["ros__parameters"]
    assert recorder["bag_path"] == str(tmp_path / "bag") and recorder["segment_s"] == 2.0
    for node in dumped.values():
        assert node["ros__parameters"]["use_sim_time"] is False


def test_the_closed_loop_launch_takes_a_namespace_and_a_fresh_bag():
    tree = ast.parse((ROOT / "launch" / "closed_loop.launch.py").read_text())
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call)]
    declared = {
        c.args[0].value: {k.arg: k.value for k in c.keywords}
        for c in calls
        if getattr(c.func, "id", "") == "DeclareLaunchArgument"
    }
    assert declared["bag_path"]["default_value"].value == ""
    assert "namespace" in declared
    nodes = [c for c in calls if getattr(c.func, "id", "") == "Node"]
    assert len(nodes) == 3
    for node in nodes:
        assert "namespace" in {k.arg for k in node.keywords}


def test_an_empty_bag_path_names_a_fresh_bag():
    import datetime

    from aslip_planner_ros.node.recorder_node import fresh_bag_path

    first = fresh_bag_path(datetime.datetime(2026, 12, 25, 7, 0, 1))
    later = fresh_bag_path(datetime.datetime(2026, 12, 25, 7, 0, 2))
    assert first.name == "aslip_bag_2026_12_25-07_00_01" and first != later
