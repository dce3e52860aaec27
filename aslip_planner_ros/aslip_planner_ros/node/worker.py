"""The solver process of the planner node (no ROS here).

One child process runs the solves, so the node keeps answering while IPOPT
works and a crashing solve cannot take the node down. Why not a
ProcessPoolExecutor: a solve here reports IPOPT progress while it runs, can be
canceled, and a dead child (killed idle or busy) has to be noticed at once and
replaced with its warm-up redone; the pool does none of these, and its
shutdown at interpreter exit prints "Bad file descriptor" tracebacks.

Protocol: two pipes. The parent sends ("run", job, kind, kwargs) and
("cancel", job); the child sends ("progress", job, dict) while a job runs,
("done", job, result dict) when it ends, and ("alive", 0, None) every
HEARTBEAT_S whatever it does (a thread of its own: CasADi releases the GIL in
its builds and solves, so the beat goes on through both). A reader thread in
the parent resolves each job's Future and watches the child: one that is
stopped (SIGSTOP, a debugger) or has sent nothing for SILENT_S is killed.
When the pipe breaks (the child died, or was killed) the reader fails the
pending job with WorkerDied and starts a new child, which redoes the warm-up.
The child exits when the parent's end of its pipe closes (and, on Linux, is
killed with the parent).
"""

from __future__ import annotations

import faulthandler
import multiprocessing
import os
import queue
import signal
import sys
import threading
import time
from concurrent.futures import Future
from dataclasses import dataclass, field

from ..core.nlp.threads import one_thread_per_solver
from ..core.requests import ErrorCode

PROGRESS_PERIOD_S = 0.05  # at most one progress message per this interval
RESPAWN_WAIT_S = 5.0  # longest wait of a job for the replacement of a dead child
# Liveness, on the steady clock. A child beats every HEARTBEAT_S; one that has
# sent nothing for SILENT_S (five beats: a loaded 2-core machine delays a
# beat by milliseconds, not by half a second) or is seen stopped is killed, so
# a pending call is answered within SILENT_S + WATCH_S of the stop, whatever
# its budget. A child that has not yet beaten (Python starting, imports) is
# given START_S.
HEARTBEAT_S = 0.1
SILENT_S = 0.5
WATCH_S = 0.05
START_S = 60.0


class WorkerDied(RuntimeError):
    """The solver process ended while a job was pending."""


@dataclass
class Job:
    """What the parent keeps of a job it sent."""

    on_progress: object = None  # callable(dict), from the reader thread
    future: Future = field(default_factory=Future)


class SolverWorker:
    """One solver process, replaced when it dies. submit() returns a Future of
    the job's result dict; at most one job runs at a time (the node answers a
    second request BUSY before submitting).

    Every child is started by one long-lived thread, which then reads its
    replies: Linux's parent-death signal fires when the *thread* that started
    the child ends, so a child started by a short-lived thread would die with it.
    """

    def __init__(
        self,
        prepare_kwargs: dict | None = None,
        on_restart=None,
        silent_s=SILENT_S,
        warm_up=None,
        on_warm=None,
    ):
        self._prepare = prepare_kwargs  # redone by every new child
        self._on_restart = on_restart  # callable(reason), for the node's log
        self._silent_limit = silent_s  # a beating child silent this long is killed
        self._lock = threading.Lock()
        self._jobs: dict[int, Job] = {}
        self._next = 0
        self._closing = False
        self._req = None
        self.process = None
        self.restarts = 0
        self._failed = ""
        self._heard = time.monotonic()  # when the child last sent anything
        self._beating = False  # the child has sent its first message
        self._killed = ""  # why the parent killed the current child, if it did
        self.prepared: Future = Future()  # the latest child's warm-up: its result dict
        # What the next child's warm-up adds to prepare_kwargs (prepare's nice,
        # stateless): a reserve process's (node.solver_pair) differs.
        self.warm_up = dict(warm_up or {})
        self._on_warm = on_warm  # callable(worker, seconds) when a child's warm-up ends
        if prepare_kwargs is None:
            self.prepared.set_result({})
        self._started = threading.Event()
        self._thread = threading.Thread(target=self._supervise, name="solver-worker", daemon=True)
        self._thread.start()
        self._started.wait()

    # -- parent side ----------------------------------------------------------
    def _supervise(self) -> None:
        try:
            while True:
                rep = self._spawn()
                self._started.set()
                if rep is None:  # closed meanwhile
                    return
                self._read(rep)
                if not self._child_ended(rep):
                    return
        except Exception as exc:  # cannot start a child: every later submit fails
            self._failed = f"{type(exc).__name__}: {exc}"
            with self._lock:
                self._closing = True
            self._started.set()

    def _spawn(self):
        ctx = multiprocessing.get_context("spawn")  # never fork a process running DDS
        req_r, req_w = ctx.Pipe(duplex=False)
        rep_r, rep_w = ctx.Pipe(duplex=False)
        one_thread_per_solver()
        process = ctx.Process(target=_serve, args=(req_r, rep_w), daemon=True)
        with self._lock:
            if self._closing:
                return None
            process.start()
            self._req, self.process = req_w, process
            self._heard, self._beating, self._killed = time.monotonic(), False, ""
        req_r.close()
        rep_w.close()
        if self._prepare is not None:
            self.prepared = self.submit("prepare", {**self._prepare, **self.warm_up})
            if self._on_warm is not None:
                t0 = time.monotonic()
                self.prepared.add_done_callback(
                    lambda f, t0=t0: f.exception() or self._on_warm(self, time.monotonic() - t0)
                )
        return rep_r

    def ready(self) -> bool:
        """Whether the child is alive and warmed up: a job sent now starts
        at once (behind the jobs sent before it)."""
        with self._lock:
            process = self.process
            if self._closing or self._killed or process is None:
                return False
        return process.is_alive() and self.prepared.done()

    def submit(self, kind: str, kwargs: dict, on_progress=None) -> Future:
        """Send a job. A child that has just died (killed, not yet replaced)
        gets none: the job waits up to RESPAWN_WAIT_S for its replacement and
        goes to it (queued behind the new child's warm-up)."""
        job = Job(on_progress)
        deadline = time.monotonic() + RESPAWN_WAIT_S
        while True:
            with self._lock:
                if self._closing:
                    raise WorkerDied(self._failed or "the solver process is shut down")
                alive = self.process is not None and self.process.is_alive()
                if alive:
                    self._next += 1
                    self._jobs[self._next] = job
                    try:
                        self._req.send(("run", self._next, kind, kwargs))
                        return job.future
                    except OSError:  # the child is gone; the supervisor replaces it
                        self._jobs.pop(self._next)
            if time.monotonic() > deadline:
                raise WorkerDied("the solver process is not running (no replacement yet)")
            time.sleep(0.01)

    def cancel(self, future: Future) -> None:
        """Ask the job of future to stop (its answer comes back CANCELED, or
        its plan when it was already done)."""
        with self._lock:
            job_id = next((i for i, job in self._jobs.items() if job.future is future), None)
            if job_id is not None:
                try:
                    self._req.send(("cancel", job_id))
                except OSError:
                    pass

    def cancel_all(self) -> None:
        """Ask the running job to stop (its answer comes back CANCELED)."""
        with self._lock:
            for job_id in self._jobs:
                try:
                    self._req.send(("cancel", job_id))
                except OSError:
                    pass

    def kill(self, why: str = "killed by the node") -> None:
        """End the child now (a hung solve); the supervisor starts a new one."""
        with self._lock:
            if self.process is not None and self.process.is_alive():
                self._killed = self._killed or why
                self.process.kill()

    def silent_s(self) -> float:
        """Seconds since the child last sent anything (a beat, progress, an answer)."""
        return time.monotonic() - self._heard

    def _read(self, conn) -> None:
        last_look = time.monotonic()
        while True:
            try:
                if not conn.poll(WATCH_S):
                    now = time.monotonic()
                    if now - last_look > 4 * WATCH_S:  # this process was paused itself:
                        self._heard = now  # the child's silence meanwhile is not its own
                    last_look = now
                    self._watch()
                    continue
                what, job_id, payload = conn.recv()
            except (EOFError, OSError):
                return
            last_look = self._heard = time.monotonic()  # the child is alive
            self._beating = True
            if what == "alive":
                continue
            with self._lock:
                job = self._jobs.get(job_id)
                if what == "done":
                    self._jobs.pop(job_id, None)
            if job is None:
                continue
            if what == "progress" and job.on_progress is not None:
                job.on_progress(payload)
            elif what == "done":
                job.future.set_result(payload)

    def _watch(self) -> None:
        """Kill a child that is stopped, or silent past its limit: it will
        answer nothing, and a robot's call must not wait for it."""
        process = self.process
        if process is None or self._killed:
            return
        silent = self.silent_s()
        if _stopped(process.pid):
            self.kill(f"the solver process was stopped (silent for {silent:.2f} s): killed")
        elif silent > (self._silent_limit if self._beating else START_S):
            self.kill(f"the solver process sent nothing for {silent:.2f} s: killed")

    def _child_ended(self, conn) -> bool:
        """Fail the pending jobs; True when a new child is to be started."""
        conn.close()
        self.process.join(timeout=5.0)
        code = self.process.exitcode
        with self._lock:
            pending, self._jobs = self._jobs, {}
            closing = self._closing
            self._req.close()
        why = self._killed or f"the solver process ended (exit code {code})"
        for job in pending.values():
            job.future.set_exception(WorkerDied(why))
        if closing:
            return False
        self.restarts += 1
        if self._on_restart is not None:
            self._on_restart(f"{why}; starting a new one")
        return True

    def close(self, timeout_s: float = 5.0) -> None:
        """Stop the child (a solve in progress is abandoned) and wait for it."""
        with self._lock:
            if self._closing:
                return
            self._closing = True
            process = self.process
            self._req.close()  # the child sees EOF and exits
        process.join(timeout_s)
        if process.is_alive():
            process.kill()
            process.join(timeout_s)
        self._thread.join(timeout_s)


def _stopped(pid: int) -> bool:
    """Whether the process is stopped (Linux: state T or t in /proc/PID/stat)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            state = f.read().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state in ("T", "t")


# -- child side ---------------------------------------------------------------
def _serve(req, rep) -> None:
    _die_with_parent()
    faulthandler.enable()  # a crash in CasADi or IPOPT prints where it was (the node's log)
    send = _Sender(rep)
    threading.Thread(target=_beat, args=(send,), daemon=True).start()
    jobs: queue.Queue = queue.Queue()
    cancel = threading.Event()
    current = [None]
    canceled = set()  # jobs canceled before they started: answered at once

    def listen():
        while True:
            try:
                msg = req.recv()
            except (EOFError, OSError):
                os._exit(0)  # the parent is gone or closed us: nothing left to serve
            if msg[0] == "cancel":
                if msg[1] == current[0]:
                    cancel.set()
                else:
                    canceled.add(msg[1])
            else:
                jobs.put(msg)

    threading.Thread(target=listen, daemon=True).start()
    state = _ChildState()
    while True:
        _, job_id, kind, kwargs = jobs.get()
        if job_id in canceled:  # its caller has had its answer
            canceled.difference_update([i for i in canceled if i <= job_id])  # (ids ascend)
            send(("done", job_id, {"code": ErrorCode.CANCELED, "reason": "canceled", "stats": {}}))
            continue
        current[0] = job_id
        cancel.clear()
        monitor = _PipeMonitor(send, job_id, cancel)
        try:
            result = _run(state, kind, kwargs, monitor)
        except Exception as exc:  # reported, the child keeps serving
            result = {
                "code": ErrorCode.INTERNAL,
                "reason": f"{type(exc).__name__}: {exc}",
                "stats": {},
            }
        if cancel.is_set() and "plan" not in result:
            result = {"code": ErrorCode.CANCELED, "reason": "canceled by the caller", "stats": {}}
        current[0] = None
        send(("done", job_id, result))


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
            send(("alive", 0, None))
        except OSError:  # the parent is gone
            os._exit(0)
        time.sleep(HEARTBEAT_S)


def _run(state, kind: str, kwargs: dict, monitor) -> dict:
    from ..core.nlp.ipopt import monitored

    with monitored(monitor):
        if kind == "prepare":
            return prepare(state, **kwargs)
        if kind == "solve":
            return solve(state, **kwargs)
    raise ValueError(f"unknown job kind {kind!r}")


class _PipeMonitor:
    """ipopt.Monitor that sends throttled progress over the reply pipe."""

    def __init__(self, send, job_id: int, cancel: threading.Event):
        self._send, self._job, self._cancel = send, job_id, cancel
        self._t0 = time.perf_counter()
        self._last = 0.0

    def due(self) -> bool:
        return time.perf_counter() - self._last >= PROGRESS_PERIOD_S

    def on_iteration(self, solve: int, iteration: int, objective: float, violation: float):
        now = time.perf_counter()
        self._last = now
        progress = dict(solves=solve, iteration=iteration, objective=objective)
        progress.update(constraint_violation=violation, elapsed=now - self._t0)
        self._send(("progress", self._job, progress))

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
    start,
    goal,
    library: str = "",
    budget_s=None,
    fallback="none",
    learn=False,
    leg=None,
    step_bounds=None,
    warm_recent=False,
    factorise=False,
) -> dict:
    """A plan dict (with the reason when it is a fallback) or an error dict.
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
        plan, raw = planner.plan_raw(start, goal, cfg, warm, budget_s, fallback, leg, bounds=bounds)
    except LibraryError as exc:
        return {"code": ErrorCode.INVALID_PARAMETERS, "reason": str(exc), "stats": {}}
    except PlanningError as exc:
        stats = exc.stats.__dict__ if exc.stats else {}
        out = {"code": exc.code, "reason": str(exc), "stats": stats}
        if exc.fallback is not None:
            out["plan"] = exc.fallback.to_dict()
        return out
    if warm_recent:
        planner.recent.remember(raw, plan.start, plan.goal)
        if factorise:
            planner.factorise(raw, plan.start, plan.goal)
    if learn and not raw.stats.warm_start and lib.serves(cfg):
        lib.add(cfg.method, (*plan.start, *plan.goal), raw, plan)
        state.save_later(lib, library)
    return {"plan": plan.to_dict()}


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
) -> dict:
    """Load and check the library, and with build, build every solver the
    config can ask for (with leg_states, also those of requests that give the
    start leg state, first, and without stateless only those; with
    warm_recent, the warm-start solvers). With nice > 0 the builds run in a
    thread of that niceness (Linux: a thread's own), so that they take only
    the cores' spare time, and the solves after them run at the process's.
    The dict holds a warning when the library cannot serve the config, an
    error code and reason when it is no library this planner can use."""
    from ..core.config import PlannerConfig
    from ..core.solve.library import LibraryError

    cfg = PlannerConfig.from_dict(config)
    try:
        lib = state.planner.load_library(library, cfg, learn)
    except LibraryError as exc:  # refused at configure, with the reason
        return {"code": ErrorCode.INVALID_PARAMETERS, "reason": str(exc)}
    if build and nice > 0:
        _in_nice_thread(nice, state.planner.prepare, cfg, lib, leg_states, warm_recent, stateless)
    elif build:
        state.planner.prepare(cfg, lib, leg_states, warm_recent, stateless)
    if lib is not None and not lib.serves(cfg):
        return {
            "warning": f"the gait library {library} was built for another problem (method, "
            "cases, nodes, control points, model or gait limits): every plan is solved cold"
        }
    return {}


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
