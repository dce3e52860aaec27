"""One linear-algebra thread per solver process (no numpy here: a process may
call it before numpy loads). ipopt calls it on import; the variables count
when IPOPT's libraries load, at the first solver built."""

from __future__ import annotations

import os

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def one_thread_per_solver() -> None:
    """Processes started from here on, and this one's IPOPT if no solver was
    built yet, run one BLAS and OpenMP thread unless told otherwise: steadier
    latency, the same plan for the same request whatever the machine's load
    (threaded sums reorder roundings), and a pool of solver processes fills
    the cores by itself."""
    for var in THREAD_VARIABLES:
        os.environ.setdefault(var, "1")
