"""Warm starts from the planner's own recent solutions (no ROS here).

Consecutive steps of a gait are close: the last solution of an NLP layout is a
better starting point for the next step than most gait-library entries. A
RecentSolutions stands where plan_step takes a library: it offers the latest
solution first, then the library's nearest entries (it serves a config when
either does).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..config import PlannerConfig
from .library import LibraryEntry

# A recent solution warm-starts a request only when its start and goal are
# this close to the request's, per component (height [l0], speed [sqrt(g l0)]):
# wide enough for the steps of a speed change (0.4 apart), while one after an
# apex error of 0.19 l0 (soft ground, height-only cases) ran IPOPT for over a
# minute where a cold solve from the case-by-case seed converged at once.
NEAR = (0.1, 0.45)
# A factorised step (Factorised) answers a request whose start and goal lie
# this close to its own, per component (height [l0], speed [sqrt(g l0)]):
# estimate noise and the errors a plan passes on are within it; chord steps
# from farther contract too slowly to beat Newton's (corrector.CHORD_CONTRACTION
# ends them where they do).
CHORD_NEAR = (0.05, 0.1)
# Factorised steps kept (the chain prepared ahead, and a stand-by).
FACTORISED = 4
# Solutions kept per NLP layout, latest first, for the continuation from the
# nearest (solver.CONTINUATION_STEP): the steps into the goals of the last few
# changes and their hold steps.
KEPT_PER_LAYOUT = 6


def _near(a, b) -> bool:
    return all(abs(x - y) <= lim for x, y, lim in zip(a, b, NEAR + NEAR))


@dataclass
class Factorised:
    """A solution with the KKT matrix of its equality rows factorised there
    (corrector.ChordCorrector): the feedback phase of a prepared step."""

    structure: tuple  # PlannerConfig.structure_key() of its NLP
    key: tuple  # (start height, speed, goal height, speed)
    span: float  # its control span (an NLP parameter)
    chord: object  # corrector.ChordCorrector


def _layout(config: PlannerConfig) -> tuple:
    # A given or a free start leg changes two constraint rows, not the layout.
    return config.with_(fixed_start_leg=False).structure_key()


class RecentSolutions:
    def __init__(self, library=None):
        self.library = library  # a GaitLibrary, or None
        self._last: dict = {}  # layout -> LibraryEntry (key: its start and goal)
        self._kept: dict = {}  # layout -> [LibraryEntry], latest first
        self._factorised: list = []  # Factorised, latest first, at most FACTORISED

    def __len__(self) -> int:
        return len(self._last)

    def remember(self, raw, start, goal) -> None:
        """Keep raw (a converged RawSolution of a step from start to goal) as
        its layout's latest."""
        config = raw.problem.config
        span = float(raw.problem.param(raw.params, "span"))
        key, layout = (*start, *goal), _layout(config)
        entry = LibraryEntry(key, raw.x, raw.lam_x, raw.lam_g, span)
        self._last[layout] = entry
        self._kept[layout] = [entry, *self._kept.get(layout, ())][:KEPT_PER_LAYOUT]

    @staticmethod
    def is_near(entry: LibraryEntry, start, goal) -> bool:
        """Whether entry warm-starts a request from start to goal (NEAR)."""
        return _near(entry.key, (*start, *goal))

    def kept(self, config: PlannerConfig) -> list:
        """The solutions kept of config's layout, latest first."""
        return list(self._kept.get(_layout(config), ()))

    def keep_factorised(self, raw, start, goal, chord) -> None:
        """Keep chord (raw's ChordCorrector) for requests near start, goal."""
        config = raw.problem.config
        span = float(raw.problem.param(raw.params, "span"))
        entry = Factorised(config.structure_key(), (*start, *goal), span, chord)
        self._factorised = [entry, *self._factorised][:FACTORISED]

    def factorised_for(self, config: PlannerConfig, start, goal) -> Factorised | None:
        """The kept factorised step of config's NLP nearest to (start, goal),
        within CHORD_NEAR; None when there is none."""
        key, structure = (*start, *goal), config.structure_key()
        near = [
            f
            for f in self._factorised
            if f.structure == structure
            and all(abs(a - b) <= lim for a, b, lim in zip(f.key, key, CHORD_NEAR + CHORD_NEAR))
        ]
        return min(near, key=lambda f: max(abs(a - b) for a, b in zip(f.key, key)), default=None)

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
