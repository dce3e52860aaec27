"""The offset sweep: a plan simulated on rigid ground at a dense, even set of
ground offsets over its range, so between the optimised cases too.

A robot meets every ground offset in the range, not only the few a robust
plan was built on (five by default: 0, +-0.05, +-0.1); at those the apex
errors are at collocation precision by construction, and between them they
are whatever the shared input does there. The study, the solve-time bench
and the library build report the sweep's largest error, not only the cases'.

Offsets in [l0], positive = the ground is higher than the plan expected (as
in simulate.py); apex errors are the larger of height [l0] and speed
[sqrt(g l0)] to the plan's goal, inf where the step fell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .plan import Plan
from .simulate import apex_error, default_offsets, simulate

# At least 21 offsets over the range (every 0.01 l0 over +-0.1): the 11 the
# paper's study simulates and the 10 midpoints between them.
SWEEP_POINTS = 21
# The range of a plan with no ground-height case of its own (a minimum-effort
# plan): the paper's +-0.1.
DEFAULT_RANGE = 0.1
# The accuracy the plans are held to at every offset (the paper's < 1e-3).
APEX_ERROR_AIM = 1e-3


def sweep_range(plan: Plan) -> float:
    """The largest ground offset among the plan's cases, or DEFAULT_RANGE
    where it has none other than 0."""
    largest = max((abs(tr.case.ground_height) for tr in plan.cases), default=0.0)
    return largest if largest > 0.0 else DEFAULT_RANGE


def sweep_offsets(points: int = SWEEP_POINTS, limit: float = DEFAULT_RANGE) -> list:
    """points evenly spaced offsets in [-limit, limit] (rounded as
    simulate.default_offsets rounds, so the study's 11 are among 21)."""
    if points < 2:
        raise ValueError(f"an offset sweep takes at least 2 points, got {points}")
    return default_offsets(points, limit)


@dataclass
class OffsetSweep:
    offsets: list
    apex_errors: list  # per offset; inf where the step fell

    @property
    def largest(self) -> float:
        return max(self.apex_errors, default=math.nan)

    @property
    def worst_offset(self) -> float:
        return self.offsets[max(range(len(self.offsets)), key=self.apex_errors.__getitem__)]

    @property
    def falls(self) -> int:
        return sum(math.isinf(e) for e in self.apex_errors)

    def record(self) -> dict:
        """JSON-ready (a fall as None)."""
        return {
            "offsets": list(self.offsets),
            "apex_errors": [None if math.isinf(e) else e for e in self.apex_errors],
        }

    @classmethod
    def from_record(cls, d: dict) -> OffsetSweep:
        errors = [math.inf if e is None else float(e) for e in d["apex_errors"]]
        return cls([float(v) for v in d["offsets"]], errors)


def offset_sweep(plan: Plan, points: int = SWEEP_POINTS, limit=None, known=()) -> OffsetSweep:
    """plan simulated at sweep_offsets(points, limit) (limit None: sweep_range);
    known: SimResults on rigid ground already run (the study's), reused at
    their offsets instead of simulated again."""
    offsets = sweep_offsets(points, sweep_range(plan) if limit is None else limit)
    ran = {round(r.offset, 9): r for r in known}
    runs = [ran.get(round(d, 9)) for d in offsets]
    errors = [apex_error(simulate(plan, d) if r is None else r) for d, r in zip(offsets, runs)]
    return OffsetSweep(offsets, errors)


def summary(sweeps: list, aim: float = APEX_ERROR_AIM) -> dict:
    """Over the sweeps of many plans (of the same offsets): the largest error
    at each offset, how many plans exceed aim anywhere, and the falls."""
    if not sweeps:
        return {"plans": 0}
    offsets = sweeps[0].offsets
    if any(s.offsets != offsets for s in sweeps):
        raise ValueError("sweeps over different offsets do not summarise together")
    per_offset = [max(s.apex_errors[i] for s in sweeps) for i in range(len(offsets))]
    worst = max(range(len(offsets)), key=per_offset.__getitem__)
    return {
        "plans": len(sweeps),
        "offsets": offsets,
        "largest_per_offset": per_offset,
        "largest": per_offset[worst],
        "worst_offset": offsets[worst],
        "plans_over_aim": sum(s.largest > aim for s in sweeps),
        "aim": aim,
        "falls": sum(s.falls for s in sweeps),
    }


def summary_lines(summ: dict, what: str = "plans") -> list:
    """Human-readable lines of a summary (the bench's and the CLI's)."""
    if not summ.get("plans"):
        return [f"offset sweep: no {what}"]
    offs = summ["offsets"]
    width = max(offs) - min(offs)
    head = (
        f"offset sweep, {summ['plans']} {what} x {len(offs)} ground offsets in "
        f"+-{width / 2:g}: largest apex error {summ['largest']:.2e} at {summ['worst_offset']:+g}, "
        f"{summ['plans_over_aim']} {what} over {summ['aim']:g}, {summ['falls']} falls"
    )
    return [
        head,
        "  offset " + " ".join(f"{d:+7.3f}" for d in offs),
        "  largest" + " ".join(f"{e:8.1e}" for e in summ["largest_per_offset"]),
    ]
