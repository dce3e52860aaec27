"""Planner settings: what the paper fixes, and every choice it leaves open."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace

from .cases import (
    HEIGHT_OFFSETS,
    CaseSpec,
    case_layout,
    coerce,
    own_touchdowns,
)
from .gait import GaitLimits
from .methods import FALLBACK_NAMES, METHOD_NAMES, PlanMethod, method_of
from .model import ModelParams
from .plan import TOUCHDOWN_INTERPOLATION
from .setpoint import LINKING_METHODS

METHODS = METHOD_NAMES  # the plan methods' names (methods.METHODS)
COLLOCATION_SCHEMES = ("trapezoidal", "hermite_simpson")
DEFAULT_OFFSETS = HEIGHT_OFFSETS
DEFAULT_DISTURBANCES = tuple(CaseSpec(offset=d) for d in DEFAULT_OFFSETS)
FALLBACKS = FALLBACK_NAMES  # "none", "min_effort", "library" (methods.FALLBACK_NAMES)
HESSIANS = ("lbfgs", "exact")
# Seeds of a robust cold solve (methods/robust.py): every case from the
# nominal step's minimum-effort solution, or each case from its own.
ROBUST_SEEDS = ("nominal", "cases")
# Version of the NLP's transcription: decision vectors (gait libraries) of
# another version are not reused. 2: no per-node input variables in the robust
# problem, limits sampled over the whole profile, braking tail.
FORMULATION = 2

# The automatic number of shared control points (control_points 0): per case
# of the robust problem, and at least. Each height case adds two goal
# conditions (apex height and speed) but one free variable of its own (its
# touchdown angle), so a fixed count leaves larger case sets ever less
# freedom. 4 per case is the 20 of the 5 default cases. 12 wide pairs
# (seed 29), cold: 9 cases with 20 solved 7 (median 19.9 s), with 36 solved
# 11 (median 0.72 s); 13 cases with 20 solved 3 of the 4 sweep pairs (20 s
# median), with 52 all 4 (at most 1.0 s) and all 12 wide ones.
CONTROL_POINTS_PER_CASE = 4
MIN_CONTROL_POINTS = 20

# The automatic goal tolerance of the disturbance cases (case_goal_tolerance
# AUTOMATIC): exact up to EXACT_GOAL_CASES cases of their own touchdown (the
# paper; the 5 default cases), CASE_GOAL_TOLERANCE [l0, sqrt(g l0)] beyond.
# Why: the cases are nearly redundant, and ever more so as they grow, so
# their exact goal conditions make a nearly rank-deficient Jacobian: from a
# seed within 5e-5 of every condition (the 5-case plan, the added cases
# simulated under it), the minimum-norm Newton step was 0.6-4 and IPOPT
# took 7-190 iterations. 16 wide pairs (seed 29), 9 cases: exactly, all
# solved, median 0.61 s, max 30.6 s; within 1e-4, median 0.72 s, max 1.6 s;
# within 3e-4, median 0.53 s, max 0.95 s. 13 cases within 3e-4: all 16, at
# most 2.9 s with the simulation; 40 pairs of seed 47: 9 and 13 cases all, at
# most 1.2 s and 4.1 s. Simulated apex errors (11 offsets): at most the band
# plus 1e-5.
AUTOMATIC = -1.0
# The set point every plan holds at its apex [l0] (apex_hold_length): inside
# the range that the moves from 20 wide plans' lift-offs reach within half the
# acceleration limit (bench/apex_hold_window.py), near where plans hold the
# leg by themselves (0.72-0.77).
APEX_HOLD_LENGTH = 0.75
EXACT_GOAL_CASES = 5
CASE_GOAL_TOLERANCE = 3e-4

# Field roles, read by structure_key/solver_key: "nlp" fields change the NLP
# that is built, "solver" fields only the IPOPT options.
_NLP = {"key": "nlp"}
# An "nlp" field whose value in the keys is a property's (the count it resolves to).
_NLP_CONTROL_POINTS = {"key": "nlp", "value": "control_points_used"}
_NLP_GOAL_TOLERANCE = {"key": "nlp", "value": "case_goal_tolerance_used"}
_SOLVER = {"key": "solver"}


@dataclass(frozen=True)
class PlannerConfig:
    """How a plan is transcribed and solved.

    disturbances: the robust problem's disturbance cases (cases.CaseSpec:
        ground offset, ground stiffness and damping, start-apex error); a
        number is a ground-height case (offset [l0], positive = the ground is
        higher than expected, a step up). The nominal case is always case 0.
    nodes: collocation nodes in (descending flight, stance, ascending flight).
    collocation: body dynamics in stance by the paper's trapezoidal rule or by
        Hermite-Simpson (flight is ballistic, which the trapezoidal rule
        integrates exactly, so flight always uses it).
    control_points: shared control points of the robust input, evenly spaced
        from the apex over span_margin times the longest case of the seed;
        0 (the default): CONTROL_POINTS_PER_CASE per case (of its own
        touchdown), at least MIN_CONTROL_POINTS (control_points_used).
    case_goal_tolerance: how closely each disturbance case of its own
        touchdown must meet the goal apex, in height [l0] and speed
        [sqrt(g l0)] alike (the nominal case meets it exactly); 0 = exactly
        (the paper), AUTOMATIC (-1, the default): exactly up to
        EXACT_GOAL_CASES such cases, CASE_GOAL_TOLERANCE beyond
        (case_goal_tolerance_used).
    robust_effort_weight: weight of the nominal case's effort in the robust
        problem (the paper uses none: a pure constraint-satisfaction problem).
    control_regularization: weight of the sum of squared shared control values
        in the robust problem (keeps IPOPT's KKT matrix regular).
    fixed_start_leg: start from a given leg state (r0, r0') instead of a free
        one that the nominal step must return to (periodic leg). plan_step
        sets it from its leg argument (given: True, none: False).
    limit_samples: the set point's length limits are imposed at this many
        evenly spaced times per control interval over the whole profile (robust),
        with a margin that makes them hold between the samples too.
    apex_leg_hold: the published set point brakes to rest once every case has
        lifted off and holds before the first case's apex (readout.apex_hold),
        so the next step's leg state is known a step ahead (plans prepared in
        advance); the NLP is the same either way.
    apex_hold_length: the set point the apex hold comes to rest at [l0], the
        same for every plan, so every step starts from the same leg state and
        a solved step answers its apex after any plan; 0 = where each plan
        has it (brakes to rest there). A plan whose window after the last
        lift-off is too short for the move brakes where it is.
    start_hold: the published set point rests at its start state for this long
        after the apex [sqrt(l0/g)] before joining the plan's profile ahead of
        the first touchdown (readout.start_hold): an answer that reaches the
        actuator within it takes over without a jump; 0 = none.
    tail_brake: after the plan's end the set point brakes to rest at this
        fraction of the acceleration limit and then holds (docs/design.md).
    limits: optional bounds on the gait's leg force, leg length and spring
        compression, and a preferred leg length at the apex (gait.GaitLimits).
    formulation: transcription version (FORMULATION); a gait library records it.
    cold_hessian: Hessian of IPOPT in a robust cold solve, "lbfgs" (limited
        memory) or "exact". On the wide sample L-BFGS solved the same pairs with
        the same accuracy, its 95th percentile a third of the exact Hessian's
        (the robust problem has no cost, so the exact Lagrangian Hessian is
        constraint curvature alone, indefinite and costly to factor).
    robust_seed: how a robust cold solve is seeded (ROBUST_SEEDS): "nominal"
        (every case starts as the nominal step's minimum-effort solution, the
        control span from its duration) or "cases" (each case from its own
        minimum-effort step, the span from the longest). On 40 wide pairs of a
        sample not tuned on, "nominal" solved 39 and "cases" 38, at a median
        IPOPT solve of 0.16 s against 0.35 s and a largest of 1.5 s against
        5.4 s: the cases' own steps each follow an input of their own, which
        the shared profile must then undo. A cold solve that does not converge
        is tried again with "cases" (methods/robust.Robust.solve_cold).
    quasi_newton_warm_iter: a robust warm start first runs IPOPT with an
        L-BFGS Hessian for at most this many iterations, then, if that has not
        converged, with the exact Hessian (0: exact Hessian only). The robust
        problem has no cost, so its multipliers, and with them the Lagrangian
        Hessian, are near zero at a solution: evaluating it buys little there.
    touchdown_interpolation: how the robust plan's touchdown schedule goes
        between the cases' touchdowns (plan.TOUCHDOWN_INTERPOLATION). Cases are
        few (5 by default), and what the schedule does between them sets the
        apex errors at the disturbances between the optimised ones. Largest
        error over 41 offsets in +-0.1, 4 pairs: "spline" (not-a-knot cubic)
        1.5e-4, 1.4e-5, 1.0e-5, 4.1e-5; "pchip" (before 0.11) 1.24e-3, 5.1e-5,
        8.0e-5, 4.2e-5; "linear" 1.9e-3, 7.6e-4, 9.4e-4, 1.5e-4.
    newton_warm_steps: a warm start of an NLP without cost (the robust
        problem without effort weight or slacks) first corrects the stored
        solution by at most this many Newton steps on its constraints
        (nlp/corrector.py), before any IPOPT run (0: IPOPT only). Any feasible
        point solves such an NLP, and from a library neighbour 3-4 steps reach
        one; where they do not (a limit the step would break, a neighbour too
        far), the IPOPT attempts follow as before.
    chord_steps: a step solved a step ahead (the node's prepare_next) keeps
        the KKT matrix of its constraints factorised at its solution; a
        request near its start (estimate noise, a missed prediction) is then
        answered by at most this many chord steps with that matrix
        (nlp/corrector.py, ChordCorrector), before any Newton step or IPOPT
        run (0: none). A result is a solution only where every constraint and
        bound holds within tol, as for every other path.
    stop_when_feasible: a solve of an NLP without cost (the robust problem
        without effort weight or slacks) ends at its first iterate that meets
        every constraint and bound within tol: every such point is a solution.
        False: IPOPT's own test, which also converges the multipliers (on
        wide cold samples that took the 95th percentile from 0.64-0.72 s to
        1.0-1.2 s; the plans' apex errors were the same).
    """

    method: str = field(default=METHOD_NAMES[0], metadata=_NLP)
    disturbances: tuple = DEFAULT_DISTURBANCES
    linking: str = field(default="linear", metadata=_NLP)
    nodes: tuple = field(default=(12, 24, 12), metadata=_NLP)
    collocation: str = field(default="hermite_simpson", metadata=_NLP)
    control_points: int = field(default=0, metadata=_NLP_CONTROL_POINTS)
    span_margin: float = 1.25
    case_goal_tolerance: float = field(default=AUTOMATIC, metadata=_NLP_GOAL_TOLERANCE)
    robust_effort_weight: float = field(default=0.0, metadata=_NLP)
    control_regularization: float = field(default=0.0, metadata=_NLP)
    fixed_start_leg: bool = field(default=False, metadata=_NLP)
    model: ModelParams = field(default_factory=ModelParams, metadata=_NLP)
    limits: GaitLimits = field(default_factory=GaitLimits, metadata=_NLP)
    limit_samples: int = field(default=6, metadata=_NLP)
    tail_brake: float = field(default=1.0, metadata=_NLP)
    apex_leg_hold: bool = True
    apex_hold_length: float = APEX_HOLD_LENGTH
    start_hold: float = 0.15
    formulation: int = field(default=FORMULATION, metadata=_NLP)
    robust_seed: str = "nominal"
    cold_hessian: str = field(default="lbfgs", metadata=_SOLVER)
    quasi_newton_warm_iter: int = field(default=25, metadata=_SOLVER)
    newton_warm_steps: int = 8
    chord_steps: int = 16
    stop_when_feasible: bool = True
    touchdown_interpolation: str = "spline"
    tol: float = field(default=1e-9, metadata=_SOLVER)
    max_iter: int = field(default=500, metadata=_SOLVER)
    max_wall_time: float = field(default=30.0, metadata=_SOLVER)

    def __post_init__(self):
        # Sequences given as lists still make a hashable config (the cache keys).
        object.__setattr__(self, "nodes", tuple(self.nodes))
        object.__setattr__(self, "disturbances", tuple(map(coerce, self.disturbances)))

    def validate(self) -> None:
        self.model.validate()
        self.limits.validate(self.model)
        method_of(self.method)  # ValueError for an unknown one
        if self.linking not in LINKING_METHODS:
            raise ValueError(f"unknown linking {self.linking!r}; use one of {LINKING_METHODS}")
        if self.collocation not in COLLOCATION_SCHEMES:
            raise ValueError(
                f"unknown collocation {self.collocation!r}; use one of {COLLOCATION_SCHEMES}"
            )
        if len(self.nodes) != 3 or any(int(n) != n or n < 3 or n > 400 for n in self.nodes):
            raise ValueError(f"nodes must be three integers in [3, 400], got {self.nodes!r}")
        if not (self.control_points == 0 or 3 <= self.control_points <= 200):
            raise ValueError(
                f"control_points must be 0 (automatic) or in [3, 200], got {self.control_points}"
            )
        tol = self.case_goal_tolerance
        if not (tol == AUTOMATIC or (math.isfinite(tol) and 0.0 <= tol <= 0.01)):
            raise ValueError(
                f"case_goal_tolerance must be -1 (automatic) or in [0, 0.01], got {tol}"
            )
        for spec in self.disturbances:
            spec.validate()
        if not (math.isfinite(self.span_margin) and 1.0 <= self.span_margin <= 3.0):
            raise ValueError(f"span_margin must be in [1, 3], got {self.span_margin}")
        if not 0 <= self.quasi_newton_warm_iter <= 1000:
            raise ValueError(
                f"quasi_newton_warm_iter must be in [0, 1000], got {self.quasi_newton_warm_iter}"
            )
        if not 0 <= self.newton_warm_steps <= 100:
            raise ValueError(f"newton_warm_steps must be in [0, 100], got {self.newton_warm_steps}")
        if not 0 <= self.chord_steps <= 100:
            raise ValueError(f"chord_steps must be in [0, 100], got {self.chord_steps}")
        if not 1 <= self.limit_samples <= 50:
            raise ValueError(f"limit_samples must be in [1, 50], got {self.limit_samples}")
        r_hold, m = self.apex_hold_length, self.model
        if not (math.isfinite(r_hold) and (r_hold == 0 or m.r0_min <= r_hold <= m.r0_max)):
            raise ValueError(
                f"apex_hold_length must be 0 (none) or in the set point's range "
                f"[{m.r0_min:g}, {m.r0_max:g}] l0, got {r_hold}"
            )
        if not (math.isfinite(self.start_hold) and 0.0 <= self.start_hold <= 0.5):
            raise ValueError(f"start_hold must be in [0, 0.5], got {self.start_hold}")
        if not (math.isfinite(self.tail_brake) and 0.05 <= self.tail_brake <= 1.0):
            raise ValueError(f"tail_brake must be in [0.05, 1], got {self.tail_brake}")
        if self.touchdown_interpolation not in TOUCHDOWN_INTERPOLATION:
            raise ValueError(
                f"touchdown_interpolation must be one of {TOUCHDOWN_INTERPOLATION}, "
                f"got {self.touchdown_interpolation!r}"
            )
        if self.robust_seed not in ROBUST_SEEDS:
            raise ValueError(f"robust_seed must be one of {ROBUST_SEEDS}, got {self.robust_seed!r}")
        if self.cold_hessian not in HESSIANS:
            raise ValueError(f"cold_hessian must be one of {HESSIANS}, got {self.cold_hessian!r}")
        if not self.max_wall_time > 0:
            raise ValueError("max_wall_time must be positive")

    @property
    def plan_method(self) -> PlanMethod:
        """The method object of this config's method (methods.METHODS)."""
        return method_of(self.method)

    @property
    def cases(self) -> tuple:
        """CaseSpecs of all cases the method plans for, nominal first (the
        nominal one alone for min_effort)."""
        return self.plan_method.cases(self)

    @property
    def own_touchdown_cases(self) -> int:
        """How many cases touch down at a time of their own (cases.own_touchdowns)."""
        return len(own_touchdowns(self.cases))

    @property
    def control_points_used(self) -> int:
        """The shared control points of the robust input: control_points, or
        where it is 0, CONTROL_POINTS_PER_CASE per case of its own touchdown,
        at least MIN_CONTROL_POINTS. A case that touches down with an earlier
        one shares that one's leg angle and meets its goal within a slack, so
        it adds no hard goal condition; and the staged seed of such a set
        (methods/robust.staged_seed) solves its own-touchdown cases alone
        with the same count."""
        if self.control_points:
            return self.control_points
        return max(MIN_CONTROL_POINTS, CONTROL_POINTS_PER_CASE * self.own_touchdown_cases)

    @property
    def case_goal_tolerance_used(self) -> float:
        """How closely the disturbance cases of their own touchdown meet the
        goal apex: case_goal_tolerance, or where it is AUTOMATIC, 0 up to
        EXACT_GOAL_CASES of them and CASE_GOAL_TOLERANCE beyond. (A case that
        touches down with an earlier one meets its goal within a slack.)"""
        if self.case_goal_tolerance != AUTOMATIC:
            return self.case_goal_tolerance
        return 0.0 if self.own_touchdown_cases <= EXACT_GOAL_CASES else CASE_GOAL_TOLERANCE

    @property
    def shares_touchdowns(self) -> bool:
        """Whether some case touches down with an earlier one (and so meets
        its goal within a slack: the problem then has a cost of its own)."""
        return self.own_touchdown_cases < len(self.cases)

    @property
    def cold_hessian_used(self) -> str:
        """The Hessian of a robust cold solve: cold_hessian, except "exact" where
        cases share a touchdown: L-BFGS then ran out of iterations on the wide
        sample."""
        return "exact" if self.shares_touchdowns else self.cold_hessian

    @property
    def quick_warm_used(self) -> bool:
        """Whether a robust warm start begins with the L-BFGS attempt
        (quasi_newton_warm_iter > 0). Not where cases share a touchdown: from
        the nearest entry of a 49-point library that attempt converged on 0 of
        20 wide requests (height+impedance), costing 0.4 s before the exact-Hessian
        solve that every one of them needed."""
        quick = self.plan_method.quick_warm
        return quick and self.quasi_newton_warm_iter > 0 and not self.shares_touchdowns

    def with_(self, **changes) -> PlannerConfig:
        return replace(self, **changes)

    def structure_key(self) -> tuple:
        """Everything that changes the NLP's structure (the cases' numbers are
        parameters): the fields marked "nlp", and per case whether its ground
        is compliant and which earlier case it shares its touchdown with."""
        return (*_values(self, "nlp"), case_layout(self.cases))

    def solver_key(self) -> tuple:
        """The NLP's structure plus the IPOPT options set from the config."""
        return (*self.structure_key(), *_values(self, "solver"))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["disturbances"] = [c.to_dict() for c in self.disturbances]
        d["nodes"] = list(self.nodes)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> PlannerConfig:
        d = dict(d)
        d["model"] = ModelParams(**d.get("model", {}))
        d["limits"] = GaitLimits(**d.get("limits", {}))
        # Written before cases were specs: "offsets", ground-height cases.
        d["disturbances"] = tuple(d.get("disturbances", d.pop("offsets", DEFAULT_OFFSETS)))
        d.pop("offsets", None)
        d["nodes"] = tuple(d.get("nodes", (12, 24, 12)))
        d.setdefault("formulation", 1)  # written before the field existed
        return cls(**d)


def _values(config: PlannerConfig, role: str) -> tuple:
    return tuple(
        getattr(config, f.metadata.get("value", f.name))
        for f in fields(config)
        if f.metadata.get("key") == role
    )
