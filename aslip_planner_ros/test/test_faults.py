"""Fault injection against the real processes over loopback DDS: killed solver
processes, request bursts, killed and interrupted recorders, a killed node's
children, a planner restarted under a running simulator, apexes with a wrong
stamp or frame, SIGINT during a solve. Each test asserts the answer, the data
kept and the processes left."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros  # needs ROS 2: pytest -m "not ros" runs the core alone

rclpy = pytest.importorskip("rclpy")
psutil = pytest.importorskip("psutil")

from aslip_planner_ros.tools.bag_report import read_bag  # noqa: E402
from aslip_planner_ros.tools.closed_loop import bag_state, run_closed_loop  # noqa: E402
from aslip_planner_ros.tools.localhost_dds import loopback_env, max_domain  # noqa: E402

from .ros_harness import (  # noqa: E402
    PlannerClient,
    code_name,
    domain_for_tests,
    init_client,
    start_node,
    stop,
    wait_until,
)

V = math.sqrt(9.81)
STEADY = (PlannerClient.apex(1.1, V), PlannerClient.apex(1.1, V))
# A one-step change no robust plan reaches (the largest height and speed
# changes at high speed): every cold attempt runs to its cap or its
# infeasibility test before the answer, 5-6 s here with any of three BLAS
# kernels, so a fault sent on its first progress feedback strikes mid-solve
# on a machine of any speed (ros_harness.PlannerClient.solving).
LONG = (PlannerClient.apex(1.0, 1.5 * V), PlannerClient.apex(1.15, 2.1 * V))
SEGMENT_S = 2.0  # the recorder's default segment: the most a kill may lose


@pytest.fixture(scope="module")
def ros(tmp_path_factory):
    init_client(domain_for_tests(50))
    client = PlannerClient("aslip_fault_client")
    yield client, tmp_path_factory
    client.close()
    rclpy.try_shutdown()


def _planner(ros, name, **params):
    """A planner process (autostart), once active. One at a time: two nodes
    of the same name would both answer every call."""
    client, tmp = ros
    client.diagnostics.clear()  # only the new node's count
    log = tmp.mktemp(name) / "planner.log"
    # Solves as slow as cold ones (no warm starts from the last solution), so a
    # solve is still running when a fault strikes.
    params = {"time_budget": -1.0, "autostart": True, "prepare_next": False, **params}
    proc = start_node("planner_node", params, log)
    assert client.plan.wait_for_service(timeout_sec=30), log.read_text()
    # autostart: active once the warm-up is done; until then INACTIVE.
    assert wait_until(lambda: _diag(client).get("active") == "True", timeout=120), log.read_text()
    return proc, log


def _diag(client) -> dict:
    if not client.diagnostics:
        return {}
    return {kv.key: kv.value for kv in client.diagnostics[-1].status[0].values}


def _fresh_diag(client) -> dict:
    n = len(client.diagnostics)
    assert wait_until(lambda: len(client.diagnostics) > n, timeout=5)
    return _diag(client)


def _gone(pid: int, timeout=10.0) -> bool:
    def dead():
        try:
            return psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            return True

    return wait_until(dead, timeout=timeout)


@pytest.fixture(scope="class")
def planner(ros):
    # On sim time with no /clock: nothing that bounds an answer or reports the
    # node's health may wait for ROS time (a simulator's /clock can stop).
    # With a warm reserve: a killed solver process is served by it.
    proc, log = _planner(ros, "planner", use_sim_time=True, solver_reserve=True)
    yield ros[0], proc, log
    assert stop(proc) == 0, log.read_text()[-2000:]


class TestOnePlanner:
    """Faults the planner process itself survives (one process for all)."""

    def test_solver_process_killed_idle_or_busy(self, planner):
        _killed_solver_process_is_replaced(planner)

    def test_a_burst_of_thirty_calls(self, planner):
        _burst_of_thirty_calls_is_answered(planner)

    def test_stamp_and_frame(self, planner):
        _apex_stamp_and_frame_are_checked(planner)

    def test_parameter_updates_are_checked_when_set(self, planner):
        _parameter_updates_are_checked(planner)

    def test_a_stopped_solver_process_is_answered_in_time_and_replaced(self, planner):
        _stopped_solver_process(planner)

    def test_a_second_planner_of_the_same_name_refuses_to_start(self, planner):
        _second_planner_of_the_same_name(planner)


def _second_planner_of_the_same_name(planner):
    """Two nodes of one name would both take every call (a caller got the
    other one's minimum-effort plans 8 times of 8) and publish on the same
    topics: the second refuses to configure, saying why, and exits 2; the
    first serves on. (A planner killed a moment ago stays in the graph, but
    publishes no diagnostics: test_the_simulator_asks_again_when_the_planner_restarts
    restarts one under its own name within that time.)"""
    client, proc, log = planner
    second = log.parent / "second.log"
    params = {"autostart": True, "method": "min_effort", "warm_up": False}
    other = start_node("planner_node", params, second)
    try:
        assert other.wait(timeout=60) == 2, second.read_text()
    finally:
        stop(other)
    text = second.read_text()
    assert f"another node named /aslip_planner is running (pid {proc.pid})" in text, text
    assert "Traceback" not in text, text
    for _ in range(4):
        res = client.call(*STEADY)
        assert code_name(res) == "SUCCESS" and res.statistics.method == "robust", res.message
    assert proc.poll() is None


# -- 1. the solver process ---------------------------------------------------------
def _killed_solver_process_is_replaced(planner):
    """The serving solver process killed idle: the warm reserve serves the
    next call (while the killed one's replacement warms up as the new
    reserve); killed busy: the pending call is answered INTERNAL, the next
    one is served."""
    client, proc, _ = planner
    assert code_name(client.call(*STEADY)) == "SUCCESS"
    assert wait_until(lambda: _fresh_diag(client)["reserve_ready"] == "True", 300)
    first = _fresh_diag(client)
    os.kill(int(first["worker_pid"]), signal.SIGKILL)  # idle
    assert wait_until(lambda: _fresh_diag(client)["worker_pid"] != first["worker_pid"], 10)
    assert _diag(client)["worker_pid"] == first["reserve_pid"]  # the warm one serves
    res = client.call(*STEADY)
    assert code_name(res) == "SUCCESS", res.message
    second = _fresh_diag(client)
    assert second["reserve_pid"] not in (first["worker_pid"], first["reserve_pid"])
    assert int(second["worker_restarts"]) == int(first["worker_restarts"]) + 1
    _, result = client.solving(*LONG)
    os.kill(int(second["worker_pid"]), signal.SIGKILL)  # busy: its solve is running
    res = client.wait(result, timeout=10).result
    assert code_name(res) == "INTERNAL" and "solver process ended" in res.message
    res = client.call(*STEADY)
    assert code_name(res) == "SUCCESS", res.message
    assert _gone(int(second["worker_pid"])) and proc.poll() is None


# -- 2. bursts -----------------------------------------------------------------------
def _burst_of_thirty_calls_is_answered(planner):
    """30 calls while a solve runs, from 30 callers and from one: every call
    is answered (BUSY, or the plan) within a bounded time, none dropped, and
    the running solve still answers (its cancel)."""
    from aslip_planner_interfaces.srv import PlanStep

    from aslip_planner_ros.node.qos import SERVICE_QOS

    client, proc, _ = planner
    # Callers that can see a burst of answers size their queues: a client's
    # default keeps 10, and with 30 clients in one node and 30 answers within
    # 50 ms one answer was lost in 2 of 5 full runs (the planner had sent all
    # 30, its log showed). One caller that sends 30 at once needs a request
    # queue that holds them too. Both use the planner's SERVICE_QOS (depth 100).
    callers = [
        client.node.create_client(PlanStep, "plan", qos_profile=SERVICE_QOS) for _ in range(30)
    ]
    bursty = client.node.create_client(PlanStep, "plan", qos_profile=SERVICE_QOS)
    assert all(c.wait_for_service(timeout_sec=10) for c in [*callers, bursty])
    # wait_for_service sees the request side only; a reply sent before the
    # server has discovered the caller's reply reader is lost (a DDS discovery
    # race, more likely on a loaded machine). So each caller first gets one
    # quick answer (INVALID_FRAME, no solve) before the burst.
    quick = client.request(client.apex(1.1, V, frame="base_link"), STEADY[1])
    for c in [*callers, bursty]:
        assert any(client.wait_done(c.call_async(quick), timeout=5) for _ in range(6))
    for source in ("thirty callers", "one caller"):
        handle, solving = client.solving(*LONG)
        t0 = time.monotonic()
        if source == "one caller":
            futures = [bursty.call_async(client.request(*STEADY)) for _ in range(30)]
        else:
            futures = [c.call_async(client.request(*STEADY)) for c in callers]
        answers = []
        for f in futures:
            assert client.wait_done(f, timeout=30), f"{source}: a call got no answer"
            answers.append(f.result())
        took = time.monotonic() - t0
        codes = [code_name(a) for a in answers]
        assert len(codes) == 30 and set(codes) <= {"BUSY", "SUCCESS"}, (source, codes)
        assert codes.count("BUSY") >= 25, (source, codes)
        assert took < 15.0, (source, took)
        client.wait(handle.cancel_goal_async())  # the running solve, still served
        assert code_name(client.wait(solving, timeout=30).result) == "CANCELED"
    for c in [*callers, bursty]:
        client.node.destroy_client(c)
    assert proc.poll() is None


# -- 7. valid numbers, wrong meaning ----------------------------------------------
def _apex_stamp_and_frame_are_checked(planner):
    client, _, _ = planner
    n_before = len(client.setpoints)
    res = client.call(client.apex(1.1, V, stamp_ns=0), STEADY[1])
    assert code_name(res) == "INVALID_STAMP" and "stamp" in res.message
    res = client.call(client.apex(1.1, V, frame="base_link"), STEADY[1])
    assert code_name(res) == "INVALID_FRAME" and "'base_link'" in res.message
    assert "'odom'" in res.message  # the message names the frames it takes
    res = client.call(STEADY[0], client.apex(1.1, V, frame="laser"))
    assert code_name(res) == "INVALID_FRAME"
    empty = client.apex(1.1, V, frame="")
    assert code_name(client.call(empty, empty)) == "SUCCESS"  # '' is documented
    odom = client.apex(1.1, V, frame="odom")  # REP 105: the continuous estimate's frame
    assert code_name(client.call(odom, STEADY[1])) == "SUCCESS"
    time.sleep(0.3)
    assert len(client.setpoints) == n_before + 2  # only the valid requests published
    # Stamps that are no time: negative, or nanoseconds of a second and more.
    for stamp in ((-5, 0), (5, 3_000_000_000)):
        bad = client.apex(1.1, V)
        bad.header.stamp.sec, bad.header.stamp.nanosec = stamp
        res = client.call(bad, STEADY[1])
        assert code_name(res) == "INVALID_STAMP" and str(stamp[0]) in res.message, res.message
    # Rejections quote SI values, as the caller sent them.
    res = client.call(client.apex(1.1, 1e9), STEADY[1])
    assert code_name(res) == "INVALID_STATE" and "1e+09 m/s" in res.message, res.message


# -- 9. the domain's other participants ---------------------------------------------
def _parameter_updates_are_checked(planner):
    """Any participant can call the parameter services: files are set at
    launch only, the problem's shape only while unconfigured, and every
    value is checked when set (refused with the reason, the old one kept)."""
    client, proc, _ = planner
    for name, value in (("library", "/tmp/planted.npz"), ("library_learn", True)):
        ok, reason = client.set_param(name, value)
        assert not ok and "read-only" in reason.lower(), (name, reason)
    assert client.get_param("library") == "" and client.get_param("library_learn") is False
    assert not os.path.exists("/tmp/planted.npz")
    ok, reason = client.set_param("control_points", 21)  # a new NLP: only at configure
    assert not ok and "configure" in reason, reason
    for name, value in (
        ("fallback", "foo"),
        ("method", "foo"),
        ("step_bounds", [math.nan, math.nan]),
        ("prediction_tolerance", [-1.0, 0.0, 0.0]),
    ):
        ok, reason = client.set_param(name, value)
        assert not ok and reason.startswith("INVALID_PARAMETERS"), (name, reason)
    assert client.get_param("fallback") == "none" and client.get_param("method") == "robust"
    # A live update is taken, and used by the next call.
    assert client.set_param("method", "min_effort")[0]
    res = client.call(*STEADY)
    assert code_name(res) == "SUCCESS" and res.statistics.method == "min_effort"
    assert not res.statistics.robust
    assert client.set_param("method", "robust")[0]
    res = client.call(*STEADY)
    assert code_name(res) == "SUCCESS" and res.statistics.robust, res.message
    assert proc.poll() is None


def _stopped_solver_process(planner):
    """SIGSTOP on the solver process, idle and mid-solve (on the solve's first
    progress feedback), with and without a budget: the worker finds the
    process stopped and kills it, so the call is answered within 1.5 s whatever
    its budget (INTERNAL, or TIMEOUT where a short budget ends first); a new
    process serves the next calls. Budgeted calls during the new one's warm-up
    are answered in time too, and do not get it killed (it beats: slow, not
    stopped)."""
    client, proc, log = planner
    assert code_name(client.call(*STEADY)) == "SUCCESS"
    for case, budget in (("idle", None), ("idle", 0.14), ("mid-solve", None), ("mid-solve", 3.0)):
        worker = int(_fresh_diag(client)["worker_pid"])
        fields = {} if budget is None else {"time_budget": [budget]}
        try:
            if case == "idle":
                os.kill(worker, signal.SIGSTOP)
                t0 = time.monotonic()
                res = client.call(*STEADY, timeout=30, **fields)
            else:
                _, result = client.solving(*LONG, **fields)
                os.kill(worker, signal.SIGSTOP)
                t0 = time.monotonic()
                res = client.wait(result, timeout=30).result
            took = time.monotonic() - t0
        finally:
            _resume(worker)
        what = (case, budget, took, res.message)
        assert took < 1.5, what
        if budget is None or budget > 1.5:  # no budget that ends first: the worker's answer
            assert code_name(res) == "INTERNAL" and "was stopped" in res.message, what
        else:
            assert code_name(res) in ("TIMEOUT", "INTERNAL"), what
        # Diagnostics keep coming (steady clock), and the stopped process goes.
        assert _gone(worker, timeout=10), case
        assert wait_until(lambda w=str(worker): _fresh_diag(client)["worker_pid"] != w, 10), case
        if budget is not None and case == "idle":  # the new process warms up: calls on budget
            fresh = int(_fresh_diag(client)["worker_pid"])
            for _ in range(3):
                t0 = time.monotonic()
                res = client.call(*STEADY, time_budget=[0.14])
                assert time.monotonic() - t0 < 0.34 and code_name(res) in ("TIMEOUT", "SUCCESS")
            time.sleep(1.5)  # past the silence limit: the warming-up process lives on
            # It serves, or is the reserve where the older reserve got warm
            # first and took over (the pair's rule: a warm one serves).
            diag = _fresh_diag(client)
            assert fresh in (int(diag["worker_pid"]), int(diag["reserve_pid"])), diag
            assert psutil.Process(fresh).status() != psutil.STATUS_ZOMBIE
        assert wait_until(lambda: code_name(client.call(*STEADY)) == "SUCCESS", 120), case
    assert "the solver process was stopped" in log.read_text()
    assert proc.poll() is None


def _resume(pid: int) -> None:
    """Undo a SIGSTOP (the process may be gone: killed, as it should be)."""
    try:
        os.kill(pid, signal.SIGCONT)
    except ProcessLookupError:
        pass


def test_files_and_values_the_node_cannot_use_are_refused(ros, tmp_path):
    """A damaged library refuses configure with the reason, and under
    autostart the process exits 2 with one line; a library to learn into in
    a missing directory is refused alike (nothing created); values that do
    not fit are refused when set, before any configure."""
    client = ros[0]
    junk = tmp_path / "junk.npz"
    junk.write_bytes(os.urandom(4096))
    log = tmp_path / "junk.log"
    proc = start_node("planner_node", {"library": str(junk), "autostart": True}, log)
    assert proc.wait(timeout=90) == 2, log.read_text()[-2000:]
    text = log.read_text()
    assert "Traceback" not in text and "configure failed" in text, text[-2000:]
    assert "cannot read gait library" in text and "autostart: configure failed" in text
    log = tmp_path / "learn.log"
    params = {"library": str(tmp_path / "missing" / "lib.npz"), "library_learn": True}
    proc = start_node("planner_node", {**params, "warm_up": False}, log)
    try:
        assert client.change_state.wait_for_service(timeout_sec=30)
        assert client.state() == "unconfigured"
        for name, value in (
            ("ground_offsets", []),
            ("ground_offsets", [math.nan]),
            ("ground_offsets", [5.0]),
            ("nodes", [0, 0, 0]),
        ):
            ok, reason = client.set_param(name, value)
            assert not ok and reason.startswith("INVALID_PARAMETERS"), (name, value, reason)
        assert client.set_param("control_points", 21)[0]  # unconfigured: the shape may change
        assert not client.transition("configure")
        assert client.state() == "unconfigured"
        assert "is not usable" in log.read_text()
        assert code_name(client.call(*STEADY)) == "INACTIVE"
        assert not (tmp_path / "missing").exists()
    finally:
        assert stop(proc) == 0, log.read_text()[-2000:]


def test_the_params_file_applies_under_any_name_and_start_up_values_are_read_only(ros, tmp_path):
    """The shipped params file is keyed /**: a planner renamed and put in a
    namespace reads it (a copy with four values changed). A start-up-only
    parameter refuses a change rather than ignoring it; apex_frames is
    checked when set and applies to the next request."""
    import yaml
    from rcl_interfaces.srv import GetParameters, SetParameters
    from rclpy.parameter import Parameter, parameter_value_to_python

    from aslip_planner_ros.tools.closed_loop import node_command

    client = ros[0]
    shipped = Path(__file__).parents[1] / "config" / "planner.yaml"
    config = yaml.safe_load(shipped.read_text())
    config["/**"]["ros__parameters"].update(
        diagnostics_rate=7.0, apex_frames=["map"], method="min_effort", warm_up=False
    )
    config["/**"]["ros__parameters"]["gait_limits"]["min_leg_length"] = 0.6  # nested: SI [m]
    path = tmp_path / "planner.yaml"
    path.write_text(yaml.safe_dump(config))
    cmd = node_command("planner_node", {}, str(path))
    cmd += ["-r", "__ns:=/robot1", "-r", "__node:=leg_planner"]
    log = tmp_path / "renamed.log"
    with open(log, "w") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)
    node = client.node
    get = node.create_client(GetParameters, "/robot1/leg_planner/get_parameters")
    put = node.create_client(SetParameters, "/robot1/leg_planner/set_parameters")
    try:
        assert get.wait_for_service(timeout_sec=30), log.read_text()[-2000:]
        names = ["diagnostics_rate", "apex_frames", "method", "warm_up"]
        names += ["gait_limits.min_leg_length", "touchdown_angle_convention"]
        got = client.wait(get.call_async(GetParameters.Request(names=names)))
        values = [parameter_value_to_python(v) for v in got.values]
        assert values == [7.0, ["map"], "min_effort", False, 0.6, "foot_ahead"], values

        def set_one(name, value):
            msg = Parameter(name, value=value).to_parameter_msg()
            res = client.wait(put.call_async(SetParameters.Request(parameters=[msg])))
            return res.results[0].successful, res.results[0].reason

        for name, value in (("diagnostics_rate", 1.0), ("warm_up", True), ("autostart", True)):
            ok, reason = set_one(name, value)
            assert not ok and "read-only" in reason, (name, reason)
        ok, reason = set_one("apex_frames", ["odom", ""])
        assert ok, reason
        # A gait limit by its nondimensional name of before 0.10: refused, naming the new one.
        ok, reason = set_one("max_leg_force", 3.0)
        assert not ok and "replaced by gait_limits.max_leg_force [N]" in reason, reason
        assert set_one("touchdown_angle_convention", "rep103") == (True, "")
        ok, reason = set_one("touchdown_angle_convention", "clockwise")
        assert not ok and "foot_ahead" in reason, reason
    finally:
        node.destroy_client(get)
        node.destroy_client(put)
        assert stop(proc) == 0, log.read_text()[-2000:]


def test_bad_parameters_of_the_other_nodes_and_the_cli_are_one_line_exit_2(tmp_path):
    """Simulator, recorder and `aslip closed-loop` check their parameters and
    files before any work starts: one line, exit 2, no traceback, nothing
    left behind (these used to end in tracebacks, exit 1 "FALL", a summary
    lost after the run, or a recorder at 100 % CPU)."""
    import subprocess
    import sys

    from aslip_planner_ros.tools.closed_loop import node_command

    bad = tmp_path / "bad.txt"
    bad.write_bytes(b"garbage \x00\x01\n1 2 3\n")
    env = {**os.environ, **loopback_env(domain_for_tests(70), tmp_path)}
    cases = [
        ("simulator_node", {"terrain": "profile", "terrain_file": str(bad)}, "expected"),
        ("simulator_node", {"terrain": "stairs", "terrain_args": [0.07, -4.0, 3.0]}, "tread"),
        ("simulator_node", {"leg_length": -1.0}, "leg_length"),
        ("simulator_node", {"publish_rate": 0.0}, "publish_rate"),
        ("simulator_node", {"bump_mode": "foo"}, "foo"),
        ("simulator_node", {"summary_path": str(tmp_path / "no" / "s.json")}, "summary_path"),
        ("recorder_node", {"segment_s": -1.0}, "segment_s"),
        ("recorder_node", {"segment_s": 0.0}, "segment_s"),
        ("recorder_node", {"bag_path": str(tmp_path / "no" / "bag")}, "no such directory"),
    ]
    for name, params, why in cases:
        res = subprocess.run(
            node_command(name, params), env=env, capture_output=True, text=True, timeout=60
        )
        out = (res.stdout + res.stderr).strip()
        assert res.returncode == 2, (name, params, out[-2000:])
        assert "Traceback" not in out and why in out, (name, params, out[-2000:])
        assert len([line for line in out.splitlines() if "ERROR" in line]) == 1, out
    assert not (tmp_path / "no").exists()
    res = subprocess.run(
        [sys.executable, "-m", "aslip_planner_ros.cli", "closed-loop", "--terrain", "profile"]
        + ["--terrain-file", str(bad), "--out-dir", str(tmp_path / "loop")],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr[-2000:]
    assert len(res.stderr.strip().splitlines()) == 1 and "bad.txt" in res.stderr, res.stderr
    assert not (tmp_path / "loop").exists()


# -- 5 and 8. the planner's own process ---------------------------------------------
def test_no_process_outlives_a_killed_planner(ros):
    client = ros[0]
    proc, log = _planner(ros, "killed")
    children = psutil.Process(proc.pid).children(recursive=True)
    assert children, "the planner has no solver process"
    worker = int(_fresh_diag(client)["worker_pid"])
    assert worker in {c.pid for c in children}
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    for child in children:
        assert _gone(child.pid), f"{child.pid} ({child.name()}) outlived the planner"


def test_sigint_during_a_solve_answers_the_call_and_exits_fast(ros):
    client = ros[0]
    proc, log = _planner(ros, "interrupted")
    children = psutil.Process(proc.pid).children(recursive=True)
    _, pending = client.solving(*LONG)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    res = client.wait(pending, timeout=10).result
    assert code_name(res) == "CANCELED" and "shutting down" in res.message, res.message
    assert proc.wait(timeout=10) == 0, log.read_text()[-2000:]
    assert time.monotonic() - t0 < 5.0
    assert all(_gone(c.pid) for c in children)
    assert "Traceback" not in log.read_text()


# -- 3 and 4. the recorder ------------------------------------------------------------
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT])
def test_a_killed_recorder_keeps_its_bag_and_the_run_goes_on(tmp_path, sig):
    """The recorder dies at about step 6 of 14: the run finishes, its
    summary comes from the simulator, and the bag opens and holds everything
    up to at most one segment before the kill."""
    killed = {}

    def kill_recorder(procs):
        # Once two step results are in finished segments (robust steps take
        # ~0.45 s each, so the run is then about a third done).
        wait_until(lambda: _recorded(tmp_path / "run" / "bag", "/sim/step_result") >= 2, 60)
        killed["wall_ns"] = time.time_ns()
        procs["recorder_node"].send_signal(sig)

    sim = {"steps": 14, "bump_mode": "uniform", "seed": 5}
    res = run_closed_loop(
        tmp_path / "run",
        # Every step solved at its apex (none prepared a step ahead, which
        # answers at once): the run lasts long enough for the kill to land in it.
        {"method": "robust", "prepare_next": False},
        sim,
        domain=domain_for_tests(60 + int(sig)),
        timeout=300,
        while_running=kill_recorder,
    )
    assert res.exit_code == 0 and len(res.steps) == 14  # the simulator's record
    assert res.recorder_exit is not None  # it ended before the run did
    contents = read_bag(res.bag)  # opens: metadata.yaml lists finished segments
    assert 2 <= len(contents.steps) < 14
    stamps = [t for t, _, _ in contents.odom]  # header stamps: simulated time
    assert stamps == sorted(stamps)
    from rosbags.highlevel import AnyReader

    with AnyReader([res.bag]) as reader:
        last = max(t for _, t, _ in reader.messages())  # receive times (wall)
    lost_s = (killed["wall_ns"] - last) / 1e9
    limit = 0.5 if sig == signal.SIGINT else SEGMENT_S + 0.5  # SIGINT closes cleanly
    assert lost_s < limit, lost_s
    contents_or_none, line = bag_state(res)
    assert contents_or_none is not None and "ended early" in line
    assert f"{len(contents.steps)} of 14 step results" in line
    summary = json.loads((res.bag.parent / "steps.json").read_text())
    assert summary["exit_code"] == 0 and len(summary["steps"]) == 14


def _recorded(bag, topic) -> int:
    """Messages of topic in the bag's finished segments (its metadata.yaml)."""
    import yaml

    try:
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    except (OSError, KeyError, TypeError):
        return 0
    counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }
    return counts.get(topic, 0)


# -- 6. a planner that restarts under a running simulator --------------------------------
def test_the_simulator_asks_again_when_the_planner_restarts(ros, tmp_path):
    """A planner killed and started again under a running simulator (clock
    waiting): the call that died with it is asked again on its activation.
    Then a planner stopped (SIGSTOP) for 2.5 s during a call: the simulator
    asks again after reask_after (an answer lost on the way would wait no
    longer), takes the first answer that comes, and the run goes on."""
    client = ros[0]
    proc, log = _planner(ros, "first")
    results = []
    from aslip_planner_interfaces.msg import StepResult

    from aslip_planner_ros.node.qos import STATE_QOS

    client.node.create_subscription(StepResult, "sim/step_result", results.append, STATE_QOS)
    summary = tmp_path / "steps.json"
    n_steps = 30  # steps left for the stop, however many passed before this client heard one
    sim_params = {"steps": n_steps, "summary_path": str(summary), "plan_timeout": 120.0}
    sim_params["reask_after"] = 1.0
    sim = start_node("simulator_node", sim_params, tmp_path / "sim.log")

    def latest() -> int:  # by the step's own index: the first results may go unheard
        return max((r.step for r in results), default=-1)

    t0 = time.monotonic()
    try:
        assert wait_until(lambda: latest() >= 1, timeout=60), (tmp_path / "sim.log").read_text()
        proc.send_signal(signal.SIGKILL)  # between or during a step's call
        proc.wait(timeout=10)
        killed_at = latest()
        proc, log = _planner(ros, "second")  # the same node, started again (~10 s warm-up)
        assert wait_until(lambda: latest() >= killed_at + 2, timeout=60), (
            tmp_path / "sim.log"
        ).read_text()
        assert latest() < n_steps - 1, "the run ended before the stop"
        proc.send_signal(signal.SIGSTOP)
        try:
            time.sleep(2.5)
        finally:
            proc.send_signal(signal.SIGCONT)
        assert sim.wait(timeout=120) == 0, (tmp_path / "sim.log").read_text()[-3000:]
    finally:
        stop(sim)
        stop(proc)
    took = time.monotonic() - t0
    sim_log = (tmp_path / "sim.log").read_text()
    assert "asking again" in sim_log or "waiting for it to become active" in sim_log, sim_log
    assert "no answer after 1.0 s: asking again" in sim_log, sim_log
    steps = json.loads(summary.read_text())["steps"]
    assert len(steps) == n_steps and all(s["success"] for s in steps)
    assert took < sim_params["plan_timeout"], took  # re-asked on activation, not after it


# -- 8. domains ---------------------------------------------------------------------------
def test_loopback_domains_up_to_232():
    assert max_domain() == 232
    assert loopback_env(232)["ROS_DOMAIN_ID"] == "232"
    assert loopback_env(150)["ROS_DOMAIN_ID"] == "150"
    with pytest.raises(ValueError, match="232"):
        loopback_env(233)


def test_closed_loop_on_a_high_domain_of_the_callers_choice(tmp_path):
    import subprocess
    import sys

    # 228: ports above Linux's ephemeral range, so nothing else holds them.
    out = subprocess.run(
        [sys.executable, "-m", "aslip_planner_ros.cli", "closed-loop", "--steps", "2",
         "--method", "min_effort", "--no-prepare", "--domain", "228",
         "--out-dir", str(tmp_path / "run")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert "simulator: all steps done (exit 0), 2 steps recorded" in out.stdout
    assert "recorder: bag" in out.stdout and "2 of 2 step results" in out.stdout
    env = (tmp_path / "run" / "aslip_fastdds_loopback_domain228.xml").read_text()
    assert "127.0.0.1" in env
    bad = subprocess.run(
        [sys.executable, "-m", "aslip_planner_ros.cli", "closed-loop", "--domain", "300",
         "--out-dir", str(tmp_path / "bad")],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert bad.returncode == 2 and "232" in bad.stderr and "Traceback" not in bad.stderr
