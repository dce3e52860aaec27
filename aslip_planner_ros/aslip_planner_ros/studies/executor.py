"""Where a study's tasks run: a local process pool, or a Dask distributed
cluster (`--scheduler tcp://HOST:8786`), behind one (submit, as_completed).

Dask (not Ray) because its futures API is the concurrent.futures one the local
pool already uses, a cluster is one `dask scheduler` plus `dask worker` per
machine with nothing else to run, and LocalCluster tests the same path in CI.
A task is a plain function of plain arguments (a config as a dict), so it
pickles to any worker; its result comes back the same from either.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import as_completed as local_completed
from contextlib import contextmanager

from ..core.nlp.threads import one_thread_per_solver

# How long a client tries to reach the scheduler: a cluster on a network
# answers within a few seconds; an address nobody serves fails after this.
CONNECT_TIMEOUT = "10s"


class SchedulerError(RuntimeError):
    """No Dask cluster to run on (distributed missing, or no scheduler there)."""


@contextmanager
def executor(scheduler: str | None, workers: int | None):
    """(submit, as_completed) of a local process pool of workers processes
    (default: one per core), or of the Dask cluster at scheduler."""
    if not scheduler:
        one_thread_per_solver()
        with ProcessPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
            yield pool.submit, local_completed
        return
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:
        raise SchedulerError(
            "--scheduler needs Dask: pip install 'aslip_planner_ros[cluster]'"
        ) from None
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError) as exc:
        raise SchedulerError(f"no Dask scheduler at {scheduler}: {exc}") from None
    with client:

        def submit(fn, *args):
            return client.submit(fn, *args, pure=False)

        yield submit, dask_completed
