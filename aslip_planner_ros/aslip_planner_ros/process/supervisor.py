"""The solver process's supervisor, in the parent (no ROS here).

One child process (process.child) runs the solves, so the node keeps
answering while IPOPT works and a crashing solve cannot take the node down.
Why not a ProcessPoolExecutor: a solve here reports IPOPT progress while it
runs, can be canceled, and a dead child (killed idle or busy) has to be
noticed at once and replaced with its warm-up redone; the pool does none of
these, and its shutdown at interpreter exit prints "Bad file descriptor"
tracebacks.

The messages are process.protocol's: the parent sends Run and Cancel, the
child Progress, Done and, every HEARTBEAT_S whatever it does, Alive (a
thread of its own: CasADi releases the GIL in its builds and solves, so the
beat goes on through both). A reader thread here resolves each job's Future
and watches the child: one that is stopped (SIGSTOP, a debugger) or has sent
nothing for SILENT_S is killed. When the pipe breaks (the child died, or was
killed) the reader fails the pending job with WorkerDied and starts a new
child, which redoes the warm-up. The child exits when the parent's end of
its pipe closes (and, on Linux, is killed with the parent).
"""

from __future__ import annotations

import multiprocessing
import threading
import time
from concurrent.futures import Future
from dataclasses import dataclass, field

from ..core.nlp.threads import one_thread_per_solver
from .child import serve
from .protocol import PREPARE, Alive, Cancel, Done, JobResult, Progress, Promote, Run

RESPAWN_WAIT_S = 5.0  # longest wait of a job for the replacement of a dead child
# Liveness, on the steady clock. A child beats every HEARTBEAT_S (protocol); one that has
# sent nothing for SILENT_S (five beats: a loaded 2-core machine delays a
# beat by milliseconds, not by half a second) or is seen stopped is killed, so
# a pending call is answered within SILENT_S + WATCH_S of the stop, whatever
# its budget. A child that has not yet beaten (Python starting, imports) is
# given START_S.
SILENT_S = 0.5
WATCH_S = 0.05
START_S = 60.0


class WorkerDied(RuntimeError):
    """The solver process ended while a job was pending."""


@dataclass
class Job:
    """What the parent keeps of a job it sent."""

    on_progress: object = None  # callable(protocol.SolveProgress), from the reader thread
    future: Future = field(default_factory=Future)


class SolverWorker:
    """One solver process, replaced when it dies. submit() returns a Future of
    the job's protocol.JobResult; at most one job runs at a time (the node answers a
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
        self.prepared: Future = Future()  # the latest child's warm-up: its JobResult
        # What the next child's warm-up adds to prepare_kwargs (prepare's nice,
        # stateless): a reserve process's (process.pair) differs.
        self.warm_up = dict(warm_up or {})
        self._on_warm = on_warm  # callable(worker, seconds) when a child's warm-up ends
        if prepare_kwargs is None:
            self.prepared.set_result(JobResult())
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
        process = ctx.Process(target=serve, args=(req_r, rep_w), daemon=True)
        with self._lock:
            if self._closing:
                return None
            process.start()
            self._req, self.process = req_w, process
            self._heard, self._beating, self._killed = time.monotonic(), False, ""
        req_r.close()
        rep_w.close()
        if self._prepare is not None:
            self.prepared = self.submit(PREPARE, {**self._prepare, **self.warm_up})
            if self._on_warm is not None:
                t0 = time.monotonic()
                self.prepared.add_done_callback(
                    lambda f, t0=t0: f.exception() or self._on_warm(self, time.monotonic() - t0)
                )
        return rep_r

    def first_warm_up(self) -> bool:
        """Whether the first child is alive and still warming up (no kill,
        no restart yet): what configure waits for, not a worker that is down."""
        with self._lock:
            process = self.process
            if self._closing or self._killed or process is None or self.restarts:
                return False
        return process.is_alive() and not self.prepared.done()

    def ready(self) -> bool:
        """Whether the child is alive and warmed up: a job sent now starts
        at once (behind the jobs sent before it)."""
        with self._lock:
            process = self.process
            if self._closing or self._killed or process is None:
                return False
        return process.is_alive() and self.prepared.done()

    def submit(self, kind: str, kwargs: dict, on_progress=None, urgent=False) -> Future:
        """Send a job (urgent: before the jobs sent before it, protocol.Run).
        A child that has just died (killed, not yet replaced) gets none: the
        job waits up to RESPAWN_WAIT_S for its replacement and goes to it
        (queued behind the new child's warm-up)."""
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
                        self._req.send(Run(self._next, kind, kwargs, urgent))
                        return job.future
                    except OSError:  # the child is gone; the supervisor replaces it
                        self._jobs.pop(self._next)
            if time.monotonic() > deadline:
                raise WorkerDied("the solver process is not running (no replacement yet)")
            time.sleep(0.01)

    def cancel(self, future: Future) -> None:
        """Ask the job of future to stop (its answer comes back CANCELED, or
        its plan when it was already done)."""
        self._send_about(future, Cancel)

    def promote(self, future: Future) -> None:
        """Run the job of future as an urgent one from now (protocol.Promote)."""
        self._send_about(future, Promote)

    def _send_about(self, future: Future, message) -> None:
        with self._lock:
            job_id = next((i for i, job in self._jobs.items() if job.future is future), None)
            if job_id is not None:
                try:
                    self._req.send(message(job_id))
                except OSError:
                    pass

    def cancel_all(self) -> None:
        """Ask the running job to stop (its answer comes back CANCELED)."""
        with self._lock:
            for job_id in self._jobs:
                try:
                    self._req.send(Cancel(job_id))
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

    @property
    def beating(self) -> bool:
        """Whether the current child has sent its first message: its silence
        is then judged against SILENT_S, before that (Python starting,
        imports) against START_S."""
        return self._beating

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
                message = conn.recv()
            except (EOFError, OSError):
                return
            last_look = self._heard = time.monotonic()  # the child is alive
            self._beating = True
            if isinstance(message, Alive):
                continue
            with self._lock:
                job = self._jobs.get(message.job_id)
                if isinstance(message, Done):
                    self._jobs.pop(message.job_id, None)
            if job is None:
                continue
            if isinstance(message, Progress) and job.on_progress is not None:
                job.on_progress(message.progress)
            elif isinstance(message, Done):
                job.future.set_result(message.result)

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
