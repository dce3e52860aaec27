"""Run the closed loop headless without `ros2 launch`: planner, simulator and
recorder as separate processes over loopback-only DDS, on a domain of their own.

(launch/closed_loop.launch.py starts the same nodes on a machine with ROS.)
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from ..core.model import Units
from .localhost_dds import loopback_env
from .step_record import read_steps

MODULE = "aslip_planner_ros.node"
# A busy process (ends by itself after an hour, should its runner die first).
HOG = "import time\nend = time.time() + 3600\nwhile time.time() < end: pass"


@dataclass
class LoopResult:
    exit_code: int  # the simulator's (its record is the run's truth)
    steps: list  # the simulator's record, one step_record.StepRecord per step
    bag: Path
    logs: Path
    recorder_exit: int | None = None  # None: stopped by the runner; else it ended by itself
    overruns: int = 0  # clocked: apexes the simulator reached late (the world waited for it)


def free_domain() -> int:
    # Distinct per process and run; 1..100 keeps the RTPS ports valid.
    return 1 + (os.getpid() + int(time.time())) % 100


def ros_args(params: dict, namespace: str = "") -> list:
    out = ["--ros-args"]
    for k, v in params.items():
        out += ["-p", f"{k}:={json.dumps(v) if isinstance(v, list | bool) else v}"]
    if namespace:
        out += ["-r", f"__ns:={absolute_namespace(namespace)}"]
    return out


def absolute_namespace(namespace: str) -> str:
    """ "/robot1" of "robot1" or "/robot1/" ("" stays the root: "")."""
    inner = namespace.strip("/")
    return f"/{inner}" if inner else ""


def node_command(
    name: str, params: dict, params_file: str | None = None, namespace: str = ""
) -> list:
    cmd = [sys.executable, "-m", f"{MODULE}.{name}", *ros_args(params, namespace)]
    if params_file:
        cmd += ["--params-file", params_file]
    return cmd


def run_closed_loop(
    out_dir,
    planner_params=None,
    sim_params=None,
    domain=None,
    timeout=600.0,
    while_running=None,
    cpu_hog=0,
    namespace="",
) -> LoopResult:
    """Run the three nodes to the simulator's end. while_running(procs), if
    given, runs in a thread once the simulator has started, with the
    processes by node name (fault injection). cpu_hog busy processes load
    the machine while the simulator runs (a robot computer with other work).
    namespace: the one namespace of all three nodes ("" = the root)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    domain = free_domain() if domain is None else domain
    env = {**os.environ, **loopback_env(domain, out)}
    bag = out / "bag"
    if bag.exists():
        raise FileExistsError(f"{bag} exists: choose a new output folder")
    summary = out / "steps.json"
    logs = out / "logs"
    logs.mkdir(exist_ok=True)
    sim = {"summary_path": str(summary), "min_subscribers": 2, **(sim_params or {})}
    procs = {}

    def start(name, params):
        log = open(logs / f"{name}.log", "w")
        procs[name] = (
            subprocess.Popen(
                node_command(name, params, namespace=namespace),
                env=env,
                stdout=log,
                stderr=subprocess.STDOUT,
            ),
            log,
        )

    try:
        start("recorder_node", {"bag_path": str(bag)})
        # The simulator holds simulated time while the planner works, so the
        # loop needs no time budget unless one is asked for.
        start("planner_node", {"time_budget": -1.0, **(planner_params or {})})
        bring_up(env, logs / "lifecycle.log", f"{absolute_namespace(namespace)}/aslip_planner")
        start("simulator_node", sim)
        for i in range(cpu_hog):
            procs[f"cpu_hog_{i}"] = (subprocess.Popen([sys.executable, "-c", HOG]), None)
        if while_running is not None:
            running = {name: proc for name, (proc, _) in procs.items()}
            threading.Thread(target=while_running, args=(running,), daemon=True).start()
        code = procs["simulator_node"][0].wait(timeout=timeout)
    finally:
        time.sleep(0.5)  # the recorder takes the last messages
        recorder_exit = procs["recorder_node"][0].poll() if "recorder_node" in procs else None
        for name, (proc, _) in procs.items():
            if name.startswith("cpu_hog"):
                proc.kill()
                proc.wait()
        for name in ("recorder_node", "planner_node", "simulator_node"):
            if name in procs:
                _stop(procs[name][0])
                procs[name][1].close()
    record = json.loads(summary.read_text()) if summary.exists() else {}
    steps = read_steps(record) if record else []
    return LoopResult(code, steps, bag, logs, recorder_exit, record.get("overruns", 0))


def bring_up(env, log_path, node="aslip_planner", timeout=600.0) -> None:
    """Configure and activate the planner through its lifecycle services, from
    a process of its own (as a robot's lifecycle manager would)."""
    cmd = [sys.executable, "-m", f"{MODULE}.lifecycle_client", node, "configure", "activate"]
    with open(log_path, "w") as log:
        code = subprocess.run(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, timeout=timeout)
    if code.returncode != 0:
        raise RuntimeError(f"{node} did not become active: see {log_path}")


def _stop(proc, grace=10.0):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def cmd_closed_loop(ns) -> int:
    from ..errors import CliError
    from ..world import terrain
    from .bag_report import (
        clocked_line,
        clocked_summary,
        format_rows,
        jump_line,
        plot_bag,
        summary_rows,
    )

    try:  # a bad terrain is the caller's error: one line, before any node starts
        args = [float(v) for v in ns.terrain_args or []]
        terrain.make(ns.terrain, args, ns.terrain_file or "", 2.0 * ns.steps + 20.0)
    except terrain.TerrainError as exc:
        raise CliError(str(exc)) from None
    budget = ns.time_budget
    if budget is None:  # clocked: the touchdown deadline; waiting: none (the robot waits)
        budget = 0.0 if ns.clock == "clocked" else -1.0
    planner = {"method": ns.method, "time_budget": budget, "fallback": ns.fallback}
    planner["prepare_next"] = ns.prepare
    # The flags are in leg units; the node takes its gait limits in SI (its
    # leg_length, mass and gravity are the defaults here).
    units = Units()
    planner["gait_limits.max_leg_force"] = units.to_si(ns.max_leg_force, "force")
    planner["gait_limits.min_leg_length"] = units.to_si(ns.min_leg_length, "length")
    planner["gait_limits.apex_leg_length"] = units.to_si(ns.apex_leg_length, "length")
    planner["case_set"] = ns.case_set
    if ns.library:
        planner["library"] = str(Path(ns.library).resolve())
    sim = loop_sim_params(ns)
    out = Path(ns.out_dir)
    print(
        f"closed loop: {ns.steps} steps, {ns.method} planner ({ns.case_set} cases), "
        f"{ns.clock} clock{'' if ns.rate_factor == 1 else f' x{ns.rate_factor:g}'}, "
        f"preparation {'on' if ns.prepare else 'off'}, terrain {ns.terrain} "
        f"{ns.terrain_args or ''}, bumps uniform in [-{ns.bump}, {ns.bump}] m "
        f"(seed {ns.seed}), goal {describe_goal(ns)} ...",
        flush=True,
    )
    try:
        res = run_closed_loop(
            out,
            planner,
            sim,
            domain=ns.domain,
            timeout=ns.timeout,
            cpu_hog=ns.cpu_hog,
            namespace=ns.namespace,
        )
    except (ValueError, FileExistsError, RuntimeError) as exc:
        raise CliError(str(exc)) from None
    rows = summary_rows(res.steps)  # the simulator's record, not the bag
    print(format_rows(rows))
    if ns.clock == "clocked":
        print(clocked_line(clocked_summary(res.steps)))
    contents, recorder_line = bag_state(res)
    if contents is not None:
        print(jump_line(contents))
    plot = out / "closed_loop.png"
    plot_bag(contents, rows, plot)
    verdict = {0: "all steps done", 1: "FALL", 2: "planning failed"}.get(res.exit_code, "error")
    print(f"simulator: {verdict} (exit {res.exit_code}), {len(res.steps)} steps recorded")
    print(f"recorder: {recorder_line}")
    print(f"plot {plot}; logs {res.logs}")
    return res.exit_code


def loop_sim_params(ns) -> dict:
    """The simulator's parameters from the closed-loop command line."""
    sim = {
        "steps": ns.steps,
        "clock": ns.clock,
        "rate_factor": ns.rate_factor,
        "bump_mode": "uniform",
        "seed": ns.seed,
        "bump_range": [-ns.bump, ns.bump],
        "terrain": ns.terrain,
    }
    if ns.terrain_args:
        sim["terrain_args"] = [float(v) for v in ns.terrain_args]
    if ns.terrain_file:
        sim["terrain_file"] = str(Path(ns.terrain_file).resolve())
    if ns.goal_schedule:
        sim.update(goal_mode="schedule", goal_schedule=[float(v) for v in ns.goal_schedule])
    if ns.ground_stiffness:
        sim["ground_stiffness"] = [float(v) for v in ns.ground_stiffness]
        sim["ground_damping"] = float(ns.ground_damping)
    return sim


def describe_goal(ns) -> str:
    if not ns.goal_schedule:
        return "fixed"
    v = ns.goal_schedule
    return "schedule " + ", ".join(
        f"{int(v[i])} steps at {v[i + 1]:g} m, {v[i + 2]:g} m/s" for i in range(0, len(v) - 2, 3)
    )


def bag_state(res: LoopResult):
    """(bag contents or None, a line on the recorder and its bag)."""
    from .bag_report import read_bag

    ended = "" if res.recorder_exit is None else f"ended early (exit {res.recorder_exit}); "
    try:
        contents = read_bag(res.bag)
    except Exception as exc:  # an unreadable bag (BagError or the reader's own) is reported
        return None, f"{ended}bag {res.bag} unreadable: {type(exc).__name__}: {exc}"
    n = sum(contents.topics.values())
    return contents, (
        f"{ended}bag {res.bag}: {n} messages, {len(contents.steps)} of "
        f"{len(res.steps)} step results"
    )
