"""What the NLP layer reads of a planner configuration and of a plan method.

core.config.PlannerConfig is one such configuration, a methods.PlanMethod
one such method; both are only described here (structural types), so that
nothing in nlp/ imports the config (which names the methods, which build on
nlp/): the import graph has no circle (scripts/import_graph.py). A field the
NLP starts to read is added here first.
"""

from __future__ import annotations

from typing import Protocol

from ..gait import GaitLimits
from ..model import ModelParams


class NlpMethod(Protocol):
    """The parts of a plan method the NLP, its solver and the read-out call."""

    name: str

    def nlp_input(self, builder, config: NlpConfig, span):
        """Its input transcription (a problem.NlpInput) for one NLP."""

    def ipopt_options(self, config: NlpConfig, mode: str) -> dict:
        """Its IPOPT options beyond the shared ones."""

    def twin_goal_tolerance(self, config: NlpConfig) -> float:
        """How closely a case sharing a touchdown meets the goal (0: its cost)."""

    def case_goal_tolerance(self, config: NlpConfig) -> float:
        """How closely a disturbance case of its own touchdown meets the goal."""

    def read_input(self, config: NlpConfig, raw, cases: list, trajectories: list, start):
        """(SetpointProfile, TouchdownSchedule) of a converged solution."""

    def read_policy(self, config: NlpConfig, raw):
        """Its stance feedback (policy.FeedbackPolicy) of a solution, or None."""


class NlpConfig(Protocol):
    """The settings an NLP is built, solved and read out with (units: the
    core's, l0 = m = g = 1)."""

    method: str  # the plan method's name (the plan's record)
    nodes: tuple  # (descent, stance, ascent) collocation nodes
    collocation: str  # "hermite_simpson" or "trapezoidal" (stance)
    fixed_start_leg: bool  # the start leg state is an NLP parameter
    model: ModelParams
    limits: GaitLimits
    tail_brake: float  # the tail's deceleration [fraction of the limit]
    apex_leg_hold: bool
    apex_hold_length: float  # [l0]; 0: where each plan has it
    start_hold: float  # [sqrt(l0/g)]
    stop_when_feasible: bool
    quasi_newton_warm_iter: int
    tol: float
    max_iter: int
    max_wall_time: float  # [s]

    @property
    def plan_method(self) -> NlpMethod: ...

    @property
    def cases(self) -> tuple:  # the CaseSpecs planned, nominal first
        ...

    def validate(self) -> None: ...

    def structure_key(self) -> tuple: ...

    def solver_key(self) -> tuple: ...

    def to_dict(self) -> dict: ...
