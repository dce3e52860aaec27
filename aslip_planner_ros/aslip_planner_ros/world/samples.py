"""Start/goal samples over the operating envelope, for benchmarks and tests.

The wide sample is what a robot asks for, not the study's grid: apex heights
1.0-1.3 l0 and speeds 0.5-1.5 sqrt(g l0), with one-step changes of up to
+-0.6 in speed and +-0.15 in height. A third of the pairs take the largest
change (in both, signs drawn at random) that stays inside the ranges; the rest
draw the change uniformly. Seeded, so every run sees the same pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Envelope:
    height: tuple = (1.0, 1.3)  # apex height above the ground [l0]
    speed: tuple = (0.5, 1.5)  # forward speed [sqrt(g l0)]
    max_dheight: float = 0.15  # largest one-step change of apex height [l0]
    max_dspeed: float = 0.6  # largest one-step change of speed [sqrt(g l0)]


WIDE = Envelope()


def _goal(rng, value, limits, max_change, extreme):
    lo, hi = max(limits[0], value - max_change), min(limits[1], value + max_change)
    if extreme:
        return hi if rng.random() < 0.5 else lo
    return rng.uniform(lo, hi)


def wide_pairs(n: int = 48, seed: int = 0, envelope: Envelope = WIDE, extreme=True) -> list:
    """n (start, goal) pairs over the envelope, rounded to 1e-3; extreme=False
    draws every change uniformly (no pair forced to the largest change)."""
    rng = np.random.default_rng(seed)
    pairs = []
    for i in range(n):
        extreme_pair = extreme and i % 3 == 0
        h0 = rng.uniform(*envelope.height)
        v0 = rng.uniform(*envelope.speed)
        h1 = _goal(rng, h0, envelope.height, envelope.max_dheight, extreme_pair)
        v1 = _goal(rng, v0, envelope.speed, envelope.max_dspeed, extreme_pair)
        pairs.append(((round(h0, 3), round(v0, 3)), (round(h1, 3), round(v1, 3))))
    return pairs
