"""The serving solver process and a warm one in reserve (no ROS here).

A solver process that dies (a crash in IPOPT, a kill) is replaced, and its
replacement builds every solver again: up to a minute on a busy 2-core
machine, a hundred steps of a running robot with nothing new solved. So a
second process (a supervisor.SolverWorker, each with its own reader thread)
warms up beside the serving one and waits: when the serving process dies,
the next job goes to the reserve at once, and the dead one's replacement,
warming up, becomes the reserve. A reserve warms up at RESERVE_NICE, on the
cores' spare time, so that it slows no solve, and builds only the solvers of
requests with a start leg state where the node plans from those (half the
work); it holds no recent solution (its first solves start from its
anchors, recent.ANCHORS, or the library, or cold). Where no reserve is
warm (it died too, or has not finished its warm-up), the serving one's
replacement builds only the cold path before it serves
(REPLACEMENT_WARM_UP), and the rest on first use. It costs the memory of
a second process (about 0.6 GB for the default problem) and its warm-up's
CPU (half a minute of a core at each start and after each swap: off by
default, `solver_reserve: true` on a robot).
"""

from __future__ import annotations

import threading
from concurrent.futures import Future

from .supervisor import SILENT_S, SolverWorker

RESERVE_NICE = 10  # a reserve's warm-up: about a tenth of a core beside busy ones
# A reserve's warm-up (child.prepare's arguments): at RESERVE_NICE, and where
# the node plans from leg states only their solvers (half the builds; a
# request without one, rare there, builds its own after a swap).
RESERVE_WARM_UP = {"nice": RESERVE_NICE, "stateless": False}
# The warm-up of a serving process's replacement where no reserve is warm:
# it serves as soon as the cold path of requests with a leg state is built
# (a quarter of the builds), and builds the warm-start solvers on their first
# use, so that the first new plans come that much sooner.
REPLACEMENT_WARM_UP = {"stateless": False, "warm_recent": False}


class SolverPair:
    """SolverWorker's interface (submit, cancel, kill, close, process,
    restarts) over the serving worker and, with reserve, a warm one beside
    it. prepared is the first serving worker's warm-up: what configure waits
    for; the reserve's goes on meanwhile and after."""

    def __init__(
        self,
        prepare_kwargs: dict | None,
        on_restart=None,
        reserve=True,
        silent_s=SILENT_S,
        on_warm=None,
    ):
        self._log = on_restart  # callable(reason), for the node's log
        self._log_warm = on_warm  # callable(text): a reserve is warm (the node's info log)
        self._lock = threading.Lock()
        self._reserve = self._replaced = None
        self._serving = SolverWorker(prepare_kwargs, self._ended, silent_s, None, self._warm)
        if reserve:
            self._reserve = SolverWorker(
                prepare_kwargs, self._ended, silent_s, RESERVE_WARM_UP, self._warm
            )
        self.prepared: Future = self._serving.prepared

    # -- which one serves ------------------------------------------------------
    def _serving_now(self) -> SolverWorker:
        """The serving worker, the reserve taking its place where it is warm
        and the serving one is not (dead, killed, or warming up again)."""
        with self._lock:
            self._swap_if_down()
            return self._serving

    def _swap_if_down(self) -> bool:
        reserve = self._reserve
        if reserve is None or self._serving.ready() or not reserve.ready():
            return False
        if self._serving.first_warm_up():
            # Not down: the first warm-up, which configure waits for, builds
            # every solver; a reserve warm before it has only those of requests
            # with a leg state, and the first step of a run has none (it built
            # its own solver at the first apex: 4.5 s here, 12-31 s beside two
            # busy processes).
            return False
        self._replaced = self._serving
        self._serving, self._reserve = reserve, self._serving
        self._serving.warm_up, self._reserve.warm_up = {}, dict(RESERVE_WARM_UP)
        return True

    def _warm(self, worker: SolverWorker, seconds: float) -> None:
        """A worker's warm-up ended: said where it is the reserve's."""
        with self._lock:
            if worker is not self._reserve or self._log_warm is None:
                return
            pid = worker.process.pid
        self._log_warm(f"the reserve solver process (pid {pid}) is warm: built in {seconds:.1f} s")

    def _ended(self, why: str) -> None:
        """A worker's child ended, in that worker's supervisor (which starts
        the new child after this, so that its process is still the dead one
        here): the reserve serves from now on where it is warm."""
        with self._lock:
            if self._reserve is None:
                dead = self._serving
            else:
                dead = self._reserve if not self._reserve.process.is_alive() else self._serving
                self._swap_if_down()
            replaced, self._replaced = dead is self._replaced, None
            if dead is self._serving:  # no reserve to take over: it serves again
                dead.warm_up = dict(REPLACEMENT_WARM_UP)
            pid = self._serving.process.pid
        if self._log is None:
            return
        if replaced:
            why += f"; the warm reserve (pid {pid}) serves meanwhile: the new one is the reserve"
        elif self._reserve is not None:
            why += " (it was the reserve)" if dead is self._reserve else " (no warm reserve)"
        self._log(why)

    # -- SolverWorker's interface ---------------------------------------------
    def submit(self, kind: str, kwargs: dict, on_progress=None, urgent=False) -> Future:
        return self._serving_now().submit(kind, kwargs, on_progress, urgent)

    def cancel(self, future: Future) -> None:
        for worker in self._workers():
            worker.cancel(future)

    def promote(self, future: Future) -> None:
        for worker in self._workers():
            worker.promote(future)

    def cancel_all(self) -> None:
        """Ask the running job to stop (the reserve's warm-up goes on)."""
        with self._lock:
            serving = self._serving
        serving.cancel_all()

    def kill(self, why: str = "killed by the node") -> None:
        """End the serving child now (a hung solve): the reserve serves next."""
        with self._lock:
            serving = self._serving
        serving.kill(why)

    @property
    def process(self):
        """The serving child (multiprocessing.Process): the one the next job
        goes to (the swap submit makes, made here too, so that what the
        diagnostics name as serving is where the next solve runs; it named
        a warming-up process while the next solve went to the warm reserve)."""
        return self._serving_now().process

    @property
    def reserve_process(self):
        """The reserve child, None without one (after the swap of `process`)."""
        with self._lock:
            self._swap_if_down()
            return None if self._reserve is None else self._reserve.process

    def reserve_ready(self) -> bool:
        """Whether a warm reserve would take the next job should the serving one die."""
        with self._lock:
            reserve = self._reserve
        return reserve is not None and reserve.ready()

    @property
    def restarts(self) -> int:
        """Children started after the first of each worker (both together)."""
        return sum(worker.restarts for worker in self._workers())

    def close(self, timeout_s: float = 5.0) -> None:
        for worker in self._workers():
            worker.close(timeout_s)

    def _workers(self) -> list:
        with self._lock:
            return [w for w in (self._serving, self._reserve) if w is not None]
