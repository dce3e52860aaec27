"""Warm starts from the planner's own recent solutions (no ROS here).

Consecutive steps of a gait are close: the last solutions of an NLP layout
are better starting points for the next step than most gait-library entries.
A RecentSolutions stands where plan_step takes a library: it offers the
nearest of its own solutions first, then the library's nearest entries (it
serves a config when either does, or when it holds anchors: hold steps across
the envelope, solved at warm-up, that the continuation starts from where
nothing recent is near).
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
# Hold steps (start = goal) solved at warm-up and kept for good per NLP layout
# (RecentSolutions.anchor; Planner.anchor), in the order solved, each within
# two continuation substeps of one before it. From the nearest of them the
# continuation reaches every step of the envelope (apex heights 1.0-1.3 l0,
# speeds 0.5-1.5 sqrt(g l0), one-step changes up to 0.15 / 0.6) in at most 3
# substeps: so the first steps after start-up, or after a swap to the reserve
# solver process, are not cold solves with nothing kept (0.3-0.7 s, 1-2.6 s
# beside two busy processes: past a step of 0.7 s). A grid of 0.1 l0 by 0.4
# sqrt(g l0): a wider envelope wants more points.
ANCHORS = (
    (1.15, 1.0),
    (1.05, 1.0),
    (1.25, 1.0),
    (1.15, 0.6),
    (1.15, 1.4),
    (1.05, 0.6),
    (1.25, 0.6),
    (1.05, 1.4),
    (1.25, 1.4),
)


def _reach(a, b) -> float:
    """How far apart two (start, goal) keys are, in units of NEAR (the
    largest component): NEAR where at most 1."""
    return max(abs(x - y) / lim for x, y, lim in zip(a, b, NEAR + NEAR))


def _near(a, b) -> bool:
    return _reach(a, b) <= 1.0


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


def _entry(raw, start, goal) -> tuple:
    """(layout, LibraryEntry) of raw, a converged RawSolution of a step from
    start to goal (the entry's key)."""
    span = float(raw.problem.param(raw.params, "span"))
    entry = LibraryEntry((*start, *goal), raw.x, raw.lam_x, raw.lam_g, span)
    return _layout(raw.problem.config), entry


class RecentSolutions:
    def __init__(self, library=None):
        self.library = library  # a GaitLibrary, or None
        self._kept: dict = {}  # layout -> [LibraryEntry], latest first
        self._anchors: dict = {}  # layout -> [LibraryEntry] (ANCHORS), in the order solved
        self._factorised: list = []  # Factorised, latest first, at most FACTORISED

    def __len__(self) -> int:
        """Solutions kept, recent and anchors."""
        return sum(map(len, self._kept.values())) + sum(map(len, self._anchors.values()))

    def remember(self, raw, start, goal) -> None:
        """Keep raw (a converged RawSolution of a step from start to goal) as
        its layout's latest."""
        layout, entry = _entry(raw, start, goal)
        self._kept[layout] = [entry, *self._kept.get(layout, ())][:KEPT_PER_LAYOUT]

    def anchor(self, raw, start, goal) -> None:
        """Keep raw (as remember takes it) for good: an anchor of its layout,
        which later solutions do not push out."""
        layout, entry = _entry(raw, start, goal)
        self._anchors.setdefault(layout, []).append(entry)

    @staticmethod
    def is_near(entry: LibraryEntry, start, goal) -> bool:
        """Whether entry warm-starts a request from start to goal (NEAR)."""
        return _near(entry.key, (*start, *goal))

    def anchored(self) -> RecentSolutions:
        """A RecentSolutions with these anchors and nothing else: what a
        solver process holds before its first step."""
        fresh = RecentSolutions(self.library)
        fresh._anchors = {layout: list(a) for layout, a in self._anchors.items()}
        return fresh

    def kept(self, config: PlannerConfig) -> list:
        """The recent solutions kept of config's layout, latest first."""
        return list(self._kept.get(_layout(config), ()))

    def anchors(self, config: PlannerConfig) -> list:
        """The anchors of config's layout, in the order solved."""
        return list(self._anchors.get(_layout(config), ()))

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
        layout = _layout(config)
        own = layout in self._kept or layout in self._anchors
        return own or (self.library is not None and self.library.serves(config))

    def nearest(self, method: str, start, goal, k: int = 2, config=None) -> list:
        """The nearest of config's layout's recent solutions and anchors (when
        config is given and one of them is NEAR; the latest on a tie), then
        the library's k nearest entries. Not the latest alone: after a goal
        change the latest is often the new goal's hold step, and the step
        prepared into the goal, which a request from a noisy apex is nearest,
        one before it (its Newton correction from the hold step failed where
        one from the step into the goal needs a single substep)."""
        found, key = [], (*start, *goal)
        if config is not None:
            own = self.kept(config) + self.anchors(config)
            best = min(own, key=lambda e: _reach(e.key, key), default=None)
            if best is not None and _near(best.key, key):
                found.append(best)
        lib = self.library
        if lib is not None and (config is None or lib.serves(config)):
            found += lib.nearest(method, start, goal, k)
        return found

    def plan(self, method: str, index: int):
        return self.library.plan(method, index)
