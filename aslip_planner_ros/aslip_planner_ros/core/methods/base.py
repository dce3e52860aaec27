"""What a plan method is: the one interface the NLP, the solver and the
read-out ask of it (the method seam). A new method is a subclass in a module
of this folder, listed in methods.METHODS."""

from __future__ import annotations


class PlanMethod:
    """One way to plan a step.

    name: the method's name (PlannerConfig.method, the plan file, the ROS
        request and parameter).
    plans_disturbances: its cases are the nominal one and the config's
        disturbance cases (else the nominal one alone).
    fallbacks: the stand-in plans a request may name for when this method's
        plan is not ready in time (solver.plan_step's fallback): another
        method's name (that method's cold solve) or "library" (the nearest
        stored plan); none: a request's fallback is not used.
    quick_warm: a warm start may begin with the capped L-BFGS attempt
        (PlannerConfig.quasi_newton_warm_iter).
    """

    name = ""
    plans_disturbances = False
    fallbacks: tuple = ()
    quick_warm = False

    @property
    def has_fallback(self) -> bool:
        """A request may name a stand-in plan for this method's."""
        return bool(self.fallbacks)

    def cases(self, config) -> tuple:
        """The CaseSpecs this method plans for, nominal first."""
        raise NotImplementedError

    def nlp_input(self, builder, config, span):
        """The method's input transcription (a problem.NlpInput) for one NLP:
        its variables, how the input reaches each case, its cost and limits.
        span: the NLP parameter of the control span."""
        raise NotImplementedError

    def ipopt_options(self, config, mode: str) -> dict:
        """IPOPT options of this method beyond the shared ones (ipopt.solver_for)."""
        return {}

    def solve_cold(self, config, start, goal, deadline, leg):
        """(config used, RawSolution) of a cold solve: the method's seed and
        its retries (leg: the given start leg state or None)."""
        raise NotImplementedError

    def read_input(self, config, raw, cases: list, trajectories: list, start):
        """(SetpointProfile, TouchdownSchedule) of a converged solution: the
        plan's input before the apex and start holds (readout.extract_plan).
        cases: the per-case arrays (Problem.read_case); trajectories: their
        plan.CaseTrajectory, which this may annotate."""
        raise NotImplementedError
