"""The planner node's solver process (process.supervisor, process.child)
and its warm reserve (process.pair) without ROS: the heartbeat goes on through CasADi's
builds, one that is stopped or silent is killed and replaced, its pending job
failed at once, and a warm reserve serves at once after a serving process
dies."""

from __future__ import annotations

import concurrent.futures
import os
import signal
import time

import pytest

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.plan import Plan
from aslip_planner_ros.core.requests import ErrorCode, StepRequest
from aslip_planner_ros.core.simulate import simulate
from aslip_planner_ros.process.pair import RESERVE_NICE, SolverPair
from aslip_planner_ros.process.protocol import SOLVE, JobResult, SolveProgress
from aslip_planner_ros.process.supervisor import SILENT_S, SolverWorker, WorkerDied

STEADY = {"request": StepRequest((1.1, 1.0), (1.1, 1.0))}


def _job(config, start, goal) -> dict:
    return {"config": config, "request": StepRequest(start, goal)}


@pytest.fixture(scope="module")
def warm_worker():
    """A worker whose child warmed up for the default config (every solver
    built: seconds of CasADi work in C++), watched meanwhile from its first
    beat on (before it, Python starting in the child is judged against
    START_S: on a loaded machine it takes over 0.25 s)."""
    config = PlannerConfig().to_dict()
    worker = SolverWorker({"config": config})
    longest = 0.0
    while not worker.prepared.done():
        if worker.beating:  # read first: a beat then has set the silence's start
            longest = max(longest, worker.silent_s())
        time.sleep(0.01)
    yield worker, config, longest
    worker.close()


def test_the_child_beats_through_its_warm_up(warm_worker):
    worker, config, longest = warm_worker
    assert worker.prepared.result() == JobResult() and worker.restarts == 0
    # The builds hold no GIL the beat waits for: never near the limit.
    assert longest < SILENT_S / 2, longest
    progress = []
    out = worker.submit(SOLVE, {"config": config, **STEADY}, progress.append).result(timeout=60)
    assert out.plan is not None and not out.failed, out
    # A cold solve iterates: its first iteration is reported, typed, in order.
    assert progress and all(isinstance(p, SolveProgress) for p in progress), progress
    assert all(a.elapsed <= b.elapsed for a, b in zip(progress, progress[1:]))


def test_an_urgent_job_runs_inside_the_job_before_it_and_a_canceled_one_never_runs(warm_worker):
    """A request's own solve (urgent) is sent while a step prepared ahead is
    solved and another waits: it is answered first, at a checkpoint of the
    running job, which then ends with its own plan; the waiting job,
    canceled meanwhile, is answered CANCELED though a job sent after it ran
    before it. Every plan must be a plan: simulated, it reaches its goal
    apex within 1e-3."""
    worker, config, _ = warm_worker
    running = worker.submit(SOLVE, _job(config, (1.0, 1.2), (1.1, 1.6)))
    waiting = worker.submit(SOLVE, _job(config, (1.0, 1.2), (1.1, 1.5)))
    worker.cancel(waiting)
    urgent = worker.submit(SOLVE, {"config": config, **STEADY}, urgent=True)
    first, _ = concurrent.futures.wait([running, urgent], 120, concurrent.futures.FIRST_COMPLETED)
    assert first == {urgent} and not running.done()
    assert waiting.result(timeout=120).code == ErrorCode.CANCELED
    for future in (running, urgent):
        out = future.result(timeout=120)
        assert out.plan is not None and not out.failed, out
        plan = Plan.from_dict(out.plan)
        for offset in (-0.1, 0.0, 0.1):
            res = simulate(plan, offset)
            assert res.success, res.reason
            assert max(abs(res.apex_height_error), abs(res.apex_speed_error)) < 1e-3


def test_a_promoted_job_runs_before_those_sent_before_it(warm_worker):
    """A step prepared ahead that a request now waits for is promoted: it is
    answered before the job running when it was promoted and the one queued
    before it, each of which still ends with its plan."""
    worker, config, _ = warm_worker
    steady = STEADY["request"]
    pairs = [((1.0, 1.2), (1.1, 1.6)), ((1.0, 1.2), (1.1, 1.5)), (steady.start, steady.goal)]
    jobs = [worker.submit(SOLVE, _job(config, s, g)) for s, g in pairs]
    worker.promote(jobs[2])
    first, _ = concurrent.futures.wait(jobs, 120, concurrent.futures.FIRST_COMPLETED)
    assert first == {jobs[2]}
    assert all(job.result(timeout=120).plan is not None for job in jobs)


def test_a_stopped_child_is_killed_its_job_failed_and_it_is_replaced(warm_worker):
    worker, config, _ = warm_worker
    pid = worker.process.pid
    os.kill(pid, signal.SIGSTOP)
    try:
        t0 = time.monotonic()
        job = worker.submit(SOLVE, {"config": config, **STEADY})
        with pytest.raises(WorkerDied, match="was stopped"):
            job.result(timeout=30)
        assert time.monotonic() - t0 < 1.5
    finally:
        try:
            os.kill(pid, signal.SIGCONT)
        except ProcessLookupError:
            pass
    deadline = time.monotonic() + 10
    while worker.process.pid == pid and time.monotonic() < deadline:
        time.sleep(0.02)
    assert worker.process.pid != pid and worker.restarts == 1
    assert worker.prepared.result(timeout=300) == JobResult()  # the new child warmed up again
    out = worker.submit(SOLVE, {"config": config, **STEADY}).result(timeout=60)
    assert out.plan is not None, out


def test_a_child_silent_past_the_limit_is_killed():
    """A limit below the beat's period: the first gap between two beats is
    silence past it (what the watch sees of a child whose beat stopped): the
    child is killed and replaced, and the restart says why."""
    reasons = []
    worker = SolverWorker(None, on_restart=reasons.append, silent_s=0.02)
    try:
        first = worker.process.pid
        deadline = time.monotonic() + 30
        while (not reasons or worker.process.pid == first) and time.monotonic() < deadline:
            time.sleep(0.01)  # the restart is said before the new child starts
        assert reasons and "sent nothing for" in reasons[0], reasons
        assert worker.restarts >= 1 and worker.process.pid != first
    finally:
        worker.close()


def _nice_of_threads(pid: int) -> set:
    """The niceness of each thread of process pid (Linux /proc), empty once it is gone."""
    out = set()
    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return out
    for tid in tids:
        try:
            with open(f"/proc/{pid}/task/{tid}/stat") as f:
                out.add(int(f.read().rsplit(")", 1)[1].split()[16]))
        except (OSError, IndexError, ValueError):
            pass
    return out


def test_a_warm_reserve_serves_at_once_when_the_serving_process_dies():
    """SolverPair: the reserve warms up in a thread at RESERVE_NICE; when the
    serving child is killed, the next job goes to the warm reserve (no
    warm-up in between), the killed one's replacement becomes the reserve,
    warms up at RESERVE_NICE in turn, and serves after the next kill. (The
    minimum-effort problem: its builds take a second, not the robust one's
    ten or more, four times over.)"""
    config = PlannerConfig(method="min_effort").to_dict()
    reasons = []
    pair = SolverPair({"config": config}, on_restart=reasons.append)
    try:
        niceness = set()
        while not (pair.prepared.done() and pair.reserve_ready()):
            niceness |= _nice_of_threads(pair.reserve_process.pid)
            time.sleep(0.01)
        assert pair.prepared.result() == JobResult()
        assert RESERVE_NICE in niceness and 0 in niceness, (
            niceness
        )  # the warm-up thread's, the rest
        assert _nice_of_threads(pair.process.pid) == {0}  # the serving one's warm-up: as the node's
        for kill in range(2):
            serving, reserve = pair.process.pid, pair.reserve_process.pid
            os.kill(serving, signal.SIGKILL)
            deadline = time.monotonic() + 10
            while pair.reserve_process.pid in (serving, reserve) and time.monotonic() < deadline:
                time.sleep(0.01)  # the dead one's replacement has started
            job = pair.submit(SOLVE, {"config": config, **STEADY})
            assert pair.process.pid == reserve  # the warm one took the job
            assert not pair.reserve_ready()  # ... while the replacement still warms up
            out = job.result(timeout=60)
            assert out.plan is not None, out
            assert pair.restarts == kill + 1
            assert f"the warm reserve (pid {reserve}) serves meanwhile" in reasons[-1], reasons
            niceness = set()
            while not pair.reserve_ready():
                niceness |= _nice_of_threads(pair.reserve_process.pid)
                time.sleep(0.01)
            assert RESERVE_NICE in niceness, niceness
    finally:
        pair.close()


def test_a_reserve_warm_first_waits_for_the_first_warm_up():
    """A reserve builds only the solvers of requests with a leg state (half
    the builds) and may be warm first; the serving process's first warm-up,
    which configure waits for, builds every solver, and it serves the first
    step of a run, which has no leg state: the reserve takes over only from
    a serving process that is down."""
    config = PlannerConfig(method="min_effort").to_dict()
    pair = SolverPair({"config": config, "leg_states": True})
    try:
        first = pair.process.pid
        while not pair.prepared.done():
            assert pair.process.pid == first, "the reserve served a first warm-up"
            time.sleep(0.005)
        assert pair.process.pid == first
        out = pair.submit(SOLVE, {"config": config, **STEADY}).result(timeout=60)
        assert out.plan is not None, out
        assert pair.process.pid == first
    finally:
        pair.close()
