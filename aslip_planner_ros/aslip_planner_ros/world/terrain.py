"""Ground profiles for the closed loop: height of the ground along the path.

Units: SI, x [m] forward in the world frame (the first apex at x = 0), height
[m] up. A profile is piecewise linear between its points; a vertical edge (a
stair riser, a kerb) is two points at the same x, the later one holding from
there on. Before the first point and after the last the end heights hold.

How a step meets the ground (the planar, point-foot model): the foot lands on
the profile's height under its touchdown point, and the stance is on that
height (the foot does not move). The ground the planner expects is the last
foothold's, so the step's ground offset is the height under the new foothold
minus the height under the last one. Flight does not collide with risers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

KINDS = ("flat", "stairs", "ramp", "profile", "mixed")


class TerrainError(ValueError):
    """A terrain description that cannot be used."""


@dataclass(frozen=True)
class Profile:
    x: tuple  # [m], nondecreasing
    height: tuple  # [m]

    def __post_init__(self):
        x, h = np.asarray(self.x, float), np.asarray(self.height, float)
        if x.ndim != 1 or len(x) == 0 or len(x) != len(h):
            raise TerrainError("a profile needs as many heights as positions, at least one")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(h))):
            raise TerrainError("profile positions and heights must be finite")
        if np.any(np.diff(x) < 0):
            raise TerrainError("profile positions must not decrease")

    def at(self, x: float) -> float:
        """Ground height [m] at x [m]."""
        xs, hs = np.asarray(self.x, float), np.asarray(self.height, float)
        i = int(np.searchsorted(xs, x, side="right"))  # first point beyond x
        if i == 0:
            return float(hs[0])
        if i == len(xs):
            return float(hs[-1])
        x0, x1, h0, h1 = xs[i - 1], xs[i], hs[i - 1], hs[i]
        return float(h0 + (h1 - h0) * (x - x0) / (x1 - x0))


def flat() -> Profile:
    return Profile((0.0,), (0.0,))


def stairs(rise: float, tread: float, count: int, start: float = 5.0, landing: float = 4.0):
    """count steps up of rise [m] each tread [m] long from x = start, a landing,
    and count steps down again (negative rise: down first)."""
    if not (math.isfinite(rise) and math.isfinite(tread) and tread > 0 and count >= 1):
        raise TerrainError(f"stairs need a finite rise, tread > 0 and count >= 1 ({rise}, {tread})")
    xs, hs, x, h = [start], [0.0], start, 0.0
    for k in range(2 * count):
        h += rise if k < count else -rise
        xs += [x, x]
        hs += [hs[-1], h]
        x += tread + (landing if k == count - 1 else 0.0)
    xs.append(x)
    hs.append(0.0)
    return Profile(tuple(xs), tuple(hs))


def ramp(slope: float, length: float, start: float = 5.0, plateau: float = 4.0) -> Profile:
    """Up at slope (rise/run) over length [m] of run, a plateau, and down again."""
    if not (math.isfinite(slope) and abs(slope) < 0.5 and length > 0 and plateau >= 0):
        raise TerrainError(f"a ramp needs |slope| < 0.5 and length > 0, got {slope}, {length}")
    top = slope * length
    xs = (start, start + length, start + length + plateau, start + 2 * length + plateau)
    return Profile(xs, (0.0, top, top, 0.0))


def mixed(length: float, rise: float = 0.07, tread: float = 4.0, slope: float = 0.02) -> Profile:
    """Flat, stairs up and down, flat, a ramp up and down, repeated to length [m].
    With the defaults, footholds up to 3.5 m apart (strides at 1.4 sqrt(g l0)
    for l0 = 1 m, longer going down) differ by at most 0.07 m: inside the
    robust cases' span (0.1 l0) with room for bumps."""
    block = [stairs(rise, tread, 4, start=6.0), ramp(slope, 12.0, start=6.0)]
    xs, hs, x0 = [0.0], [0.0], 0.0
    while x0 < length:
        for part in block:
            xs += [x0 + x for x in part.x]
            hs += list(part.height)
            x0 = xs[-1] + 6.0
        xs.append(x0)
        hs.append(0.0)
    return Profile(tuple(xs), tuple(hs))


def load(path) -> Profile:
    """A recorded profile: text, two columns x [m] and height [m] (comma or
    whitespace separated), '#' starts a comment."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise TerrainError(f"cannot read terrain file {path}: {exc.strerror}") from None
    xs, hs = [], []
    for n, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].replace(",", " ").split()
        if not line:
            continue
        try:
            x, h = (float(v) for v in line)
        except ValueError:
            raise TerrainError(f"{path}:{n}: expected 'x_m height_m'") from None
        xs.append(x)
        hs.append(h)
    if not xs:
        raise TerrainError(f"terrain file {path} holds no points")
    return Profile(tuple(xs), tuple(hs))


DEFAULT_ARGS = {"stairs": (0.07, 4.0, 3), "ramp": (0.02, 12.0)}


def make(kind: str, args=(), path: str = "", length: float = 2000.0) -> Profile:
    """A profile by name: flat; stairs (rise m, tread m, count; default 0.07,
    4, 3); ramp (slope, run m; default 0.02, 12); profile (file at path);
    mixed (rise m, tread m, slope; default 0.07, 4, 0.02) over length [m]."""
    args = [float(a) for a in args] or list(DEFAULT_ARGS.get(kind, ()))
    try:
        if kind == "flat":
            return flat()
        if kind == "stairs":
            rise, tread, count = args
            return stairs(rise, tread, int(count))
        if kind == "ramp":
            slope, run = args
            return ramp(slope, run)
        if kind == "mixed":
            return mixed(length, *args)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, TerrainError):
            raise
        raise TerrainError(f"terrain {kind!r}: wrong arguments {args}") from None
    if kind == "profile":
        return load(path)
    raise TerrainError(f"unknown terrain {kind!r}; use one of {KINDS}")


LANDING_TRIES = 4


def land(profile: Profile, simulate_at, x_apex: float, level: float, extra: float = 0.0):
    """Run one step on the profile: (result, offset [m], the profile's height
    under the new foothold [m]).

    simulate_at(offset) runs the step on ground offset [m] from the expected
    one and returns (result, foot x [m] forward of the apex). level is the
    profile's height under the last foothold [m] (the ground the plan
    expects); extra is added to the step's offset (a bump relative to the last
    foothold, not part of the profile). The touchdown point depends on the
    ground, so the offset is found by fixed-point iteration from the level
    ground; a foot that keeps landing across an edge takes the higher side.
    """
    offset = extra
    tried = []
    for _ in range(LANDING_TRIES):
        res, foot = simulate_at(offset)
        if not math.isfinite(foot):  # no touchdown: the ground under it does not matter
            return res, offset, level + offset - extra
        ground = profile.at(x_apex + foot)
        new = ground - level + extra
        if abs(new - offset) < 1e-9:
            return res, offset, ground
        tried.append(new)
        offset = new
    offset = max(tried[-2:])
    res, _ = simulate_at(offset)
    return res, offset, level + offset - extra
