"""Goal schedules for the closed loop: the goal apex asked for at each step.

Units are the caller's (the simulator node uses SI: m and m/s). Three kinds:
    fixed     one goal for every step
    schedule  segments (steps, height, speed): each goal held for its number
              of steps, the last one held after the end
    ramp      a target approached from the first apex by at most a rate per
              step in height and in speed (then held)
random_schedule draws a schedule: a new goal, uniform in given ranges, after
every 1-3 steps (say), as an operator or a higher planner changes it at any
apex.
A goal far from the apex is the planner's to split into steps
(core.solve.sequence); a ramp does the splitting in the schedule instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

MODES = ("fixed", "schedule", "ramp")


class ScheduleError(ValueError):
    """A goal schedule that cannot be used."""


@dataclass(frozen=True)
class GoalSchedule:
    mode: str
    goal: tuple  # fixed: the goal; ramp: the target
    segments: tuple = ()  # schedule: ((steps, height, speed), ...)
    rate: tuple = (math.inf, math.inf)  # ramp: largest change per step (height, speed)
    start: tuple = (0.0, 0.0)  # ramp: the first apex

    def __post_init__(self):
        if self.mode not in MODES:
            raise ScheduleError(f"unknown goal mode {self.mode!r}; use one of {MODES}")
        if self.mode == "schedule":
            if not self.segments:
                raise ScheduleError("goal schedule: no segments")
            for steps, h, v in self.segments:
                if steps < 1 or steps != int(steps) or not (math.isfinite(h) and math.isfinite(v)):
                    raise ScheduleError(f"goal schedule segment ({steps}, {h}, {v}) is invalid")
        if self.mode == "ramp" and not all(r > 0 for r in self.rate):
            raise ScheduleError(f"goal rate must be positive, got {self.rate}")

    @classmethod
    def from_flat(cls, values, goal=(0.0, 0.0)) -> GoalSchedule:
        """A schedule from a flat list [steps, height, speed, steps, ...]."""
        values = [float(v) for v in values]
        if not values or len(values) % 3:
            raise ScheduleError(
                f"goal_schedule needs triples (steps, height, speed), got {len(values)} numbers"
            )
        segments = tuple(tuple(values[i : i + 3]) for i in range(0, len(values), 3))
        return cls("schedule", tuple(goal), segments=segments)

    def at(self, step: int) -> tuple:
        """The goal (height, speed) asked for at step (0 = the first apex's)."""
        if self.mode == "fixed":
            return self.goal
        if self.mode == "schedule":
            k = step
            for steps, h, v in self.segments:
                if k < steps:
                    return h, v
                k -= steps
            return self.segments[-1][1], self.segments[-1][2]
        pairs = zip(self.start, self.goal, self.rate)
        return tuple(_towards(s, g, r * (step + 1)) for s, g, r in pairs)

    @property
    def length(self) -> int:
        """Steps the schedule spells out (fixed and ramp: 0, none)."""
        return int(sum(s[0] for s in self.segments)) if self.mode == "schedule" else 0


def _towards(value: float, target: float, most: float) -> float:
    return value + max(-most, min(most, target - value))


def random_schedule(steps: int, hold, heights, speeds, seed: int = 0) -> GoalSchedule:
    """A schedule of goals drawn uniformly from heights = (low, high) and
    speeds = (low, high), each held for a whole number of steps drawn
    uniformly from hold = (fewest, most), spelling out at least steps steps
    (the same for the same seed)."""
    fewest, most = (int(v) for v in hold)
    if not 1 <= fewest <= most:
        raise ScheduleError(f"goal hold must be 1 <= fewest <= most steps, got {tuple(hold)}")
    for name, (lo, hi) in (("heights", heights), ("speeds", speeds)):
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ScheduleError(f"goal {name} range must be finite, low <= high: {(lo, hi)}")
    import numpy as np

    rng = np.random.default_rng(seed)
    segments, total = [], 0
    while total < steps:
        n = int(rng.integers(fewest, most + 1))
        segments.append((n, float(rng.uniform(*heights)), float(rng.uniform(*speeds))))
        total += n
    return GoalSchedule("schedule", segments[0][1:], segments=tuple(segments))
