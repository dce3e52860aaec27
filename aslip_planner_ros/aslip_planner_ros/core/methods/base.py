"""What a plan method is: the one interface the NLP, the solver and the
read-out ask of it (the method seam). A new method is a subclass in a module
of this folder, listed in methods.METHODS."""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields

# Field roles of a config's and a method's options, read by
# PlannerConfig.structure_key/solver_key: an "nlp" field changes the NLP that
# is built, a "solver" field only the IPOPT options; "value" names the
# derived value (a config attribute) the key holds in place of the field's.
NLP_FIELD = {"key": "nlp"}
SOLVER_FIELD = {"key": "solver"}


@functools.cache
def _field_names(cls) -> tuple:
    return tuple(f.name for f in fields(cls))


def nlp_field_valued(derived: str) -> dict:
    return {"key": "nlp", "value": derived}


@dataclass(frozen=True)
class MethodOptions:
    """A plan method's own settings (PlanMethod.options_type), held by the
    config (PlannerConfig.options_for). This base has none."""

    def validate(self, config) -> None:
        """ValueError for a value the method cannot plan with."""

    @classmethod
    def field_names(cls) -> tuple:
        return _field_names(cls)

    @classmethod
    def from_dict(cls, d: dict):
        """Its options from a file's record; names it does not know (a
        newer version's) are left out."""
        known = cls.field_names()
        return cls(
            **{k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items() if k in known}
        )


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
    plans_policy: its plans carry a stance feedback (Plan.policy) that a
        robot must apply beside the set point.
    options_type: the dataclass of the method's own settings (MethodOptions);
        the config holds one per method (PlannerConfig.options_for) and
        answers their fields by name too (config.control_points).
    derived: names of this method's functions f(config) that a config with
        this method answers as attributes (config.control_points_used).
    """

    name = ""
    plans_disturbances = False
    fallbacks: tuple = ()
    quick_warm = False
    plans_policy = False
    options_type = MethodOptions
    derived: tuple = ()

    @property
    def has_fallback(self) -> bool:
        """A request may name a stand-in plan for this method's."""
        return bool(self.fallbacks)

    def cases(self, config) -> tuple:
        """The CaseSpecs this method plans for, nominal first."""
        raise NotImplementedError

    def case_goal_tolerance(self, config) -> float:
        """How closely a disturbance case of its own touchdown must meet the
        goal apex in the NLP (0: exactly)."""
        return 0.0

    def twin_goal_tolerance(self, config) -> float:
        """How closely a case that touches down with an earlier one must
        meet the goal apex, as a constraint (no cost); 0: as closely as the
        input allows (its error in the cost)."""
        return 0.0

    def nlp_input(self, builder, config, span):
        """The method's input transcription (a problem.NlpInput) for one NLP:
        its variables, how the input reaches each case, its cost and limits.
        span: the NLP parameter of the control span."""
        raise NotImplementedError

    def ipopt_options(self, config, mode: str) -> dict:
        """IPOPT options of this method beyond the shared ones (ipopt.solver_for)."""
        return {}

    def solve_cold(self, config, request, deadline):
        """(config used, RawSolution) of a cold solve of a requests.StepRequest
        (its start, goal and leg state: given, or None): the method's seed and
        its retries, within deadline (nlp.ipopt.Deadline)."""
        raise NotImplementedError

    def read_input(self, config, raw, cases: list, trajectories: list, start):
        """(SetpointProfile, TouchdownSchedule) of a converged solution: the
        plan's input before the apex and start holds (readout.extract_plan).
        cases: the per-case arrays (Problem.read_case); trajectories: their
        plan.CaseTrajectory, which this may annotate."""
        raise NotImplementedError

    def read_policy(self, config, raw):
        """The plan's stance feedback (a policy.FeedbackPolicy) of a converged
        solution, or None: the plan is its set point alone (open loop)."""
        return None
