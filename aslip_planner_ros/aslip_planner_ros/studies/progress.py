"""Progress of a long run: one line on stderr, rewritten in place."""

from __future__ import annotations

import math
import sys


def show_progress(done: int, total: int, elapsed_s: float, solved: int) -> None:
    """done of total, the time so far and the time left, estimated from the
    solved items (done less those taken from an earlier run)."""
    left = (total - done) * elapsed_s / solved if solved > 0 else math.nan
    pct = 100.0 * done / total if total else 100.0
    left_s = "?" if math.isnan(left) else f"{left / 60:.1f} min"
    print(
        f"\r[{done}/{total}] {pct:5.1f}%  elapsed {elapsed_s / 60:.1f} min  left ~{left_s}   ",
        end="",
        file=sys.stderr,
        flush=True,
    )
