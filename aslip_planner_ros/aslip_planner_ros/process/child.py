"""The solver process itself (no ROS here): it serves process.protocol's
messages, one job at a time in the order they came, urgent ones (a
request's own solve) first and inside a running job that is not urgent, at
its next checkpoint (ipopt.Monitor.checkpoint: an IPOPT iteration, a Newton
or chord step, between a solve, its factorisation and its readout), with a
heartbeat thread and a listening thread beside the jobs
(supervisor.SolverWorker starts it and reads its replies). Without that, a
request's solve waited behind a step prepared ahead, up to 94 ms, and one
waited past the robot's touchdown."""

from __future__ import annotations

import collections
import faulthandler
import os
import signal
import sys
import threading
import time

from ..core.requests import ErrorCode
from .protocol import (
    HEARTBEAT_S,
    PREPARE,
    PROGRESS_PERIOD_S,
    SOLVE,
    Alive,
    Cancel,
    Done,
    JobResult,
    Progress,
    Promote,
    SolveProgress,
)


def serve(req, rep) -> None:
    """The child's main loop (a multiprocessing target): req and rep, its
    ends of the two pipes."""
    _die_with_parent()
    faulthandler.enable()  # a crash in CasADi or IPOPT prints where it was (the node's log)
    send = _Sender(rep)
    threading.Thread(target=_beat, args=(send,), daemon=True).start()
    jobs = _Jobs()
    state = _ChildState()
    threading.Thread(target=_listen, args=(req, jobs), daemon=True).start()
    while True:
        _execute(jobs.take(), jobs, state, send)


def _listen(req, jobs) -> None:
    """The listening thread: jobs, cancels and promotes from the parent."""
    while True:
        try:
            msg = req.recv()
        except (EOFError, OSError):
            os._exit(0)  # the parent is gone or closed us: nothing left to serve
        if isinstance(msg, Cancel):
            jobs.cancel(msg.job_id)
        elif isinstance(msg, Promote):
            jobs.promote(msg.job_id)
        else:
            jobs.put(msg)


def _execute(run, jobs, state, send) -> None:
    """Run one job and send its Done (in the main thread; an urgent one also
    at a checkpoint of the job it interrupts)."""
    cancel = jobs.start(run.job_id)
    if cancel is None:  # canceled before it started: its caller has had its answer
        send(Done(run.job_id, JobResult(ErrorCode.CANCELED, "canceled")))
        return
    serve_urgent = None if run.urgent else lambda: _serve_urgent(jobs, state, send)
    monitor = _PipeMonitor(send, run.job_id, cancel, jobs, serve_urgent)
    try:
        result = _run(state, run.kind, run.kwargs, monitor)
    except Exception as exc:  # reported, the child keeps serving
        result = JobResult(ErrorCode.INTERNAL, f"{type(exc).__name__}: {exc}")
    finally:
        jobs.end(run.job_id)
    if cancel.is_set() and result.plan is None:
        result = JobResult(ErrorCode.CANCELED, "canceled by the caller")
    send(Done(run.job_id, result))


def _serve_urgent(jobs, state, send) -> None:
    """Every urgent job waiting, run now (a checkpoint of a job that is not)."""
    while (run := jobs.take_urgent()) is not None:
        _execute(run, jobs, state, send)


class _Jobs:
    """The jobs sent and not yet started, urgent ones (a request's own solve,
    protocol.Run.urgent, and promoted ones) first, each kind in the order
    sent; and the cancel events of the jobs running (an urgent one may run
    inside another)."""

    def __init__(self):
        self._lock = threading.Condition()
        self._urgent: collections.deque = collections.deque()
        self._other: collections.deque = collections.deque()
        self._waiting: set = set()  # ids of the queued jobs
        self._canceled: set = set()  # queued ones canceled: answered CANCELED at their turn
        self._running: dict = {}  # job id -> its cancel event

    def put(self, run) -> None:
        with self._lock:
            (self._urgent if run.urgent else self._other).append(run)
            self._waiting.add(run.job_id)
            self._lock.notify()

    def take(self):
        """The next job, urgent first (blocks until there is one)."""
        with self._lock:
            while not (self._urgent or self._other):
                self._lock.wait()
            return (self._urgent or self._other).popleft()

    def take_urgent(self):
        """The next urgent job, or None."""
        with self._lock:
            return self._urgent.popleft() if self._urgent else None

    def urgent_waiting(self) -> bool:
        return bool(self._urgent)  # a read of a deque's length: no lock needed

    def cancel(self, job_id: int) -> None:
        """Stop job_id: a running one at its next check, a queued one before
        it starts; any other (ended meanwhile) is left alone."""
        with self._lock:
            if job_id in self._running:
                self._running[job_id].set()
            elif job_id in self._waiting:
                self._canceled.add(job_id)

    def promote(self, job_id: int) -> None:
        """A queued job_id runs next, as an urgent one does (at the running
        job's next checkpoint), and still gives way to urgent ones: the
        caller that waits for it may stop waiting and send its own solve.
        A running or ended one is left alone."""
        with self._lock:
            for run in self._other:
                if run.job_id == job_id:
                    self._other.remove(run)
                    self._urgent.append(run)
                    return

    def start(self, job_id: int):
        """job_id's cancel event, now that it runs; None where it was canceled."""
        with self._lock:
            self._waiting.discard(job_id)
            if job_id in self._canceled:
                self._canceled.discard(job_id)
                return None
            event = self._running[job_id] = threading.Event()
            return event

    def end(self, job_id: int) -> None:
        with self._lock:
            self._running.pop(job_id, None)


class _Sender:
    """The reply pipe's one writer: the beat and the jobs share it, and a
    Connection's send is not safe from two threads at once."""

    def __init__(self, rep):
        self._rep, self._lock = rep, threading.Lock()

    def __call__(self, message) -> None:
        with self._lock:
            self._rep.send(message)


def _beat(send) -> None:
    """Say every HEARTBEAT_S that this process is alive (steady clock)."""
    while True:
        try:
            send(Alive())
        except OSError:  # the parent is gone
            os._exit(0)
        time.sleep(HEARTBEAT_S)


def _run(state, kind: str, kwargs: dict, monitor) -> JobResult:
    from ..core.nlp.ipopt import monitored

    with monitored(monitor):
        if kind == PREPARE:
            return prepare(state, **kwargs)
        if kind == SOLVE:
            return solve(state, **kwargs)
    raise ValueError(f"unknown job kind {kind!r}")


class _PipeMonitor:
    """ipopt.Monitor that sends throttled progress over the reply pipe. A job
    that is not urgent gives way to urgent ones (serve_urgent runs them)."""

    def __init__(self, send, job_id: int, cancel: threading.Event, jobs=None, serve_urgent=None):
        self._send, self._job, self._cancel = send, job_id, cancel
        self._jobs, self._serve_urgent = jobs, serve_urgent
        self._t0 = time.perf_counter()
        self._last = 0.0

    def gives_way(self) -> bool:
        return self._serve_urgent is not None and self._jobs.urgent_waiting()

    def checkpoint(self) -> None:
        if self.gives_way():
            self._serve_urgent()

    def due(self) -> bool:
        return time.perf_counter() - self._last >= PROGRESS_PERIOD_S

    def on_iteration(self, solve: int, iteration: int, objective: float, violation: float):
        now = time.perf_counter()
        self._last = now
        progress = SolveProgress(solve, iteration, objective, violation, now - self._t0)
        self._send(Progress(self._job, progress))

    def stop_requested(self) -> bool:
        return self._cancel.is_set()


def _die_with_parent() -> None:
    """On Linux the kernel kills this process when the parent dies, even by
    SIGKILL (no orphaned solver holding its memory)."""
    if sys.platform.startswith("linux"):
        import ctypes

        pr_set_pdeathsig = 1
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL)


# -- the jobs (in the child) ------------------------------------------------------
class _ChildState:
    """What the solver process keeps between jobs: its planner.Planner (the
    built solvers, the gait libraries by path, the latest solution per NLP
    layout) and the one thread that writes library files, in order."""

    def __init__(self):
        from ..core.solve.planner import Planner

        self.planner = Planner()
        self._saves = None

    def save_later(self, lib, path: str) -> None:
        from concurrent.futures import ThreadPoolExecutor

        self._saves = self._saves or ThreadPoolExecutor(max_workers=1)
        self._saves.submit(_save, lib, path)


def solve(
    state: _ChildState,
    config: dict,
    request,
    library: str = "",
    fallback="none",
    learn=False,
    step_bounds=None,
    warm_recent=False,
    factorise=False,
) -> JobResult:
    """A plan of request (core.requests.StepRequest: its start, goal, leg
    state and budget) (with the code and reason where it is a fallback) or a
    failure.
    With step_bounds (height, speed), goals beyond them are planned towards
    through intermediate apexes (core.solve.sequence). With warm_recent, the latest
    solution of the same NLP layout (kept in this process: a prepared step,
    or the step before) is tried as a warm start before the library's
    entries, and this solve's is kept in turn; with factorise too (a step
    prepared a step ahead), kept with its KKT matrix factorised, so that a
    request near its start is answered by chord steps. With learn, a plan solved
    cold is added to the library, whose file a background thread then
    rewrites (atomically), after the answer."""
    from ..core.config import PlannerConfig
    from ..core.solve.library import LibraryError
    from ..core.solve.sequence import StepBounds
    from ..core.solve.solver import PlanningError

    planner = state.planner
    cfg = PlannerConfig.from_dict(config)
    try:
        lib = planner.load_library(library, cfg, learn)
        warm = lib
        if warm_recent:
            planner.recent.library = lib
            warm = planner.recent
        bounds = None if step_bounds is None else StepBounds(*step_bounds)
        plan, raw = planner.plan_request_raw(request, cfg, warm, fallback, bounds=bounds)
    except LibraryError as exc:
        return JobResult(ErrorCode.INVALID_PARAMETERS, str(exc))
    except PlanningError as exc:
        stats = exc.stats.__dict__ if exc.stats else {}
        fallback = None if exc.fallback is None else exc.fallback.to_dict()
        return JobResult(exc.code, str(exc), stats, fallback)
    if warm_recent:
        planner.recent.remember(raw, plan.start, plan.goal)
        if factorise:
            planner.factorise(raw, plan.start, plan.goal)
    if learn and not raw.stats.warm_start and lib.serves(cfg):
        lib.add(cfg.method, (*plan.start, *plan.goal), raw, plan)
        state.save_later(lib, library)
    return JobResult(plan=plan.to_dict())


def prepare(
    state: _ChildState,
    config: dict,
    library: str = "",
    learn=False,
    leg_states=False,
    warm_recent=False,
    build=True,
    nice=0,
    stateless=True,
) -> JobResult:
    """Load and check the library, and with build, build every solver the
    config can ask for (with leg_states, also those of requests that give the
    start leg state, first, and without stateless only those; with
    warm_recent, the warm-start solvers). With nice > 0 the builds run in a
    thread of that niceness (Linux: a thread's own), so that they take only
    the cores' spare time, and the solves after them run at the process's.
    The result holds a warning when the library cannot serve the config, an
    error code and reason when it is no library this planner can use."""
    from ..core.config import PlannerConfig
    from ..core.solve.library import LibraryError

    cfg = PlannerConfig.from_dict(config)
    try:
        lib = state.planner.load_library(library, cfg, learn)
    except LibraryError as exc:  # refused at configure, with the reason
        return JobResult(ErrorCode.INVALID_PARAMETERS, str(exc))
    if build and nice > 0:
        _in_nice_thread(nice, state.planner.prepare, cfg, lib, leg_states, warm_recent, stateless)
    elif build:
        state.planner.prepare(cfg, lib, leg_states, warm_recent, stateless)
    if lib is not None and not lib.serves(cfg):
        return JobResult(
            warning=f"the gait library {library} was built for another problem (method, "
            "cases, nodes, control points, model or gait limits): every plan is solved cold"
        )
    return JobResult()


def _in_nice_thread(nice: int, fn, *args) -> None:
    """fn(*args) in a thread of niceness nice (where the system allows it),
    waited for; its exception raised here."""
    failed = []

    def run():
        try:
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), nice)
        except (OSError, AttributeError):  # not Linux: at the process's priority
            pass
        try:
            fn(*args)
        except BaseException as exc:  # raised in the job's thread below
            failed.append(exc)

    thread = threading.Thread(target=run, name="warm-up", daemon=True)
    thread.start()
    thread.join()
    if failed:
        raise failed[0]


def _save(lib, path: str) -> None:
    """A library file rewrite, in the save thread: a refusal is reported on
    the solver process's stderr (the node's log), the entries stay in memory."""
    from ..core.solve.library import LibraryError

    try:
        lib.save(path)
    except (LibraryError, OSError) as exc:
        print(f"gait library not saved: {exc}", file=sys.stderr, flush=True)
