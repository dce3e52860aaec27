"""The planner a caller owns: its solvers, its gait libraries, its recent
solutions (no ROS here).

solver.plan_step is a plain function on the process's shared solver cache;
a Planner keeps what planning builds for its caller alone, bounded
(ipopt.SolverCache), visible (sizes) and resettable (clear): the planner
node's solver process holds one, each worker of a study holds one.
"""

from __future__ import annotations

import os

from ..config import PlannerConfig
from ..model import FREE_LEG
from ..nlp import ipopt
from ..requests import StepRequest
from . import sequence, solver
from .library import GaitLibrary, check_path
from .recent import ANCHORS, RecentSolutions


class Planner:
    """config: the settings of calls that give none; library: the gait
    library warm starts come from (GaitLibrary or None); max_problems,
    max_solvers: the solver cache's bounds."""

    def __init__(self, config=None, library=None, max_problems=16, max_solvers=48):
        self.config = config or PlannerConfig()
        self.library = library
        self.solvers = ipopt.SolverCache(max_problems, max_solvers)
        self.recent = RecentSolutions()  # recent solutions and anchors per NLP layout
        self._libraries: dict = {}  # loaded gait libraries by path
        self._prepared: set = set()  # solver keys prepare_once has built

    def plan(self, start, goal, **kwargs):
        """solver.plan_step on this planner's solvers (a Plan; PlanningError)."""
        return self.plan_raw(start, goal, **kwargs)[0]

    def plan_raw(
        self,
        start,
        goal,
        config=None,
        library=None,
        budget_s=None,
        fallback="none",
        leg=None,
        leg_reset=True,
        bounds=None,
    ):
        """(plan, RawSolution): solver.plan_step_raw, or with bounds (a
        sequence.StepBounds) the first step towards goal (sequence.plan_towards).
        library: where warm starts come from (default: the planner's)."""
        config = config or self.config
        library = self.library if library is None else library
        with ipopt.using(self.solvers):
            if bounds is not None:
                return sequence.plan_towards(
                    config, start, goal, library, budget_s, fallback, leg, bounds
                )
            return solver.plan_step_raw(
                config, start, goal, library, budget_s, fallback, leg, leg_reset
            )

    def plan_request_raw(
        self, request: StepRequest, config=None, library=None, fallback="none", bounds=None
    ):
        """plan_raw of a requests.StepRequest (its start, goal, leg state and
        budget): the solver process's one entry."""
        return self.plan_raw(
            request.start,
            request.goal,
            config,
            library,
            request.budget_s,
            fallback,
            request.leg,
            bounds=bounds,
        )

    def prepare(
        self, config=None, library=None, leg_states=False, warm=False, stateless=True
    ) -> None:
        """solver.prepare on this planner's solvers: build every solver a
        request may need; with warm (warm starts from recent solutions), also
        the anchors (anchor)."""
        config = config or self.config
        library = self.library if library is None else library
        with ipopt.using(self.solvers):
            solver.prepare(config, library, leg_states, warm, stateless)
        if warm:
            # With leg_states, from the leg state a request starts from where
            # every plan holds its apex set point (the continuation moves the
            # apexes, not the leg), on the solvers built for it.
            leg = None
            if leg_states:
                hold = config.apex_hold_length
                leg = (hold, 0.0) if hold > 0 else FREE_LEG
            self.anchor(config, leg)

    def anchor(self, config=None, leg=None) -> int:
        """Solve the hold steps at recent.ANCHORS on config's NLP, from leg
        (r0, r0'; None: a free leg), the first cold, each next by continuation
        from those solved, and keep them for good (RecentSolutions.anchor), so
        that a step with nothing recent near it is reached by continuation,
        not solved cold. The number kept: 0 where warm starts are not
        corrected by Newton steps (an NLP with a cost); an anchor that is not
        solved is left out."""
        config = config or self.config
        if not solver.newton_used(config):
            return 0
        kept = 0
        for apex in ANCHORS:
            try:
                plan, raw = self.plan_raw(
                    apex, apex, config=config, library=self.recent, leg=leg, leg_reset=False
                )
            except solver.PlanningError:
                continue
            self.recent.anchor(raw, plan.start, plan.goal)
            kept += 1
        return kept

    def factorise(self, raw, start, goal) -> float:
        """Keep raw (a solution of an NLP without cost, of a step from start
        to goal) with its KKT matrix factorised, for the chord steps that
        answer requests near it (recent.RecentSolutions.factorised_for); the
        seconds it took (0 where the NLP has a cost: no chord steps there)."""
        if raw.problem.has_cost or raw.problem.config.chord_steps == 0:
            return 0.0
        ipopt.checkpoint()  # urgent work waiting runs before the factorisation
        with ipopt.using(self.solvers):
            corrector = ipopt.corrector_for(raw.problem.config)
            chord = corrector.factorise(raw.x, raw.params, pause=ipopt.checkpoint)
        self.recent.keep_factorised(raw, start, goal, chord)
        return chord.factorise_s

    def prepare_once(self, config=None) -> None:
        """prepare, unless this planner has done it for config's solvers (and
        kept them)."""
        config = config or self.config
        key = config.solver_key()
        if key not in self._prepared or not self.solvers.keeps(config):
            self.prepare(config)
            self._prepared.add(key)

    def load_library(self, path: str, config=None, learn: bool = False):
        """The gait library at path (loaded once, checked against config's
        NLPs: solver.check_library); with learn, a new empty one where the
        file does not exist yet. None for no path. LibraryError when the file
        cannot serve as one."""
        if not path:
            return None
        if path not in self._libraries:
            config = config or self.config
            check_path(path, learn)
            if learn and not os.path.lexists(path):
                lib = GaitLibrary.empty(config)
            else:
                lib = GaitLibrary.load(path)
            with ipopt.using(self.solvers):
                solver.check_library(config, lib)
            self._libraries[path] = lib
        return self._libraries[path]

    def sizes(self) -> dict:
        """What the planner keeps: NLPs, solvers, libraries, recent solutions."""
        problems, solvers = self.solvers.sizes()
        return {
            "problems": problems,
            "solvers": solvers,
            "libraries": len(self._libraries),
            "recent": len(self.recent),
        }

    def clear(self) -> None:
        """Drop every built NLP and solver, library and recent solution."""
        self.solvers.clear()
        self._libraries.clear()
        self._prepared.clear()
        self.recent = RecentSolutions()
