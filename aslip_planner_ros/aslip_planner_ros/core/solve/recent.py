"""Warm starts from the planner's own recent solutions (no ROS here).

Consecutive steps of a gait are close: the last solution of an NLP layout is a
better starting point for the next step than most gait-library entries. A
RecentSolutions stands where plan_step takes a library: it offers the latest
solution first, then the library's nearest entries (it serves a config when
either does).
"""

from __future__ import annotations

from ..config import PlannerConfig
from .library import LibraryEntry

# A recent solution warm-starts a request only when its start and goal are
# this close to the request's, per component (height [l0], speed [sqrt(g l0)]):
# wide enough for the steps of a speed change (0.4 apart), while one after an
# apex error of 0.19 l0 (soft ground, height-only cases) ran IPOPT for over a
# minute where a cold solve from the case-by-case seed converged at once.
NEAR = (0.1, 0.45)


def _near(a, b) -> bool:
    return all(abs(x - y) <= lim for x, y, lim in zip(a, b, NEAR + NEAR))


def _layout(config: PlannerConfig) -> tuple:
    # A given or a free start leg changes two constraint rows, not the layout.
    return config.with_(fixed_start_leg=False).structure_key()


class RecentSolutions:
    def __init__(self, library=None):
        self.library = library  # a GaitLibrary, or None
        self._last: dict = {}  # layout -> LibraryEntry (key: its start and goal)

    def __len__(self) -> int:
        return len(self._last)

    def remember(self, raw, start, goal) -> None:
        """Keep raw (a converged RawSolution of a step from start to goal) as
        its layout's latest."""
        config = raw.problem.config
        span = float(raw.problem.param(raw.params, "span"))
        key = (*start, *goal)
        self._last[_layout(config)] = LibraryEntry(key, raw.x, raw.lam_x, raw.lam_g, span)

    def serves(self, config: PlannerConfig) -> bool:
        own = _layout(config) in self._last
        return own or (self.library is not None and self.library.serves(config))

    def nearest(self, method: str, start, goal, k: int = 2, config=None) -> list:
        """The latest solution of config's layout (when config is given, one
        is kept and it is NEAR), then the library's k nearest entries."""
        found = []
        own = self._last.get(_layout(config)) if config is not None else None
        if own is not None and _near(own.key, (*start, *goal)):
            found.append(own)
        lib = self.library
        if lib is not None and (config is None or lib.serves(config)):
            found += lib.nearest(method, start, goal, k)
        return found

    def plan(self, method: str, index: int):
        return self.library.plan(method, index)
