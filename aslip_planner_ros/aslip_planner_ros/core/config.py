"""Planner settings: what the paper fixes, and every choice it leaves open.
The settings of one plan method only are that method's (PlanMethod.
options_type, in its module); the config holds them (method_options)."""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, field, fields, replace

from .cases import HEIGHT_OFFSETS, CaseSpec, case_layout, coerce, own_touchdowns
from .gait import GaitLimits
from .methods import FALLBACK_NAMES, METHOD_NAMES, PlanMethod, method_of
from .methods import METHODS as METHODS_BY_NAME
from .methods.base import NLP_FIELD, SOLVER_FIELD
from .methods.robust import (  # noqa: F401  (their earlier home, still importable)
    AUTOMATIC,
    CASE_GOAL_TOLERANCE,
    CONTROL_POINTS_PER_CASE,
    EXACT_GOAL_CASES,
    HESSIANS,
    MIN_CONTROL_POINTS,
    ROBUST_SEEDS,
)
from .model import ModelParams
from .requests import RequestLimits

METHODS = METHOD_NAMES  # the plan methods' names (methods.METHODS)
COLLOCATION_SCHEMES = ("trapezoidal", "hermite_simpson")
DEFAULT_OFFSETS = HEIGHT_OFFSETS
DEFAULT_DISTURBANCES = tuple(CaseSpec(offset=d) for d in DEFAULT_OFFSETS)
FALLBACKS = FALLBACK_NAMES  # "none", "min_effort", "library" (methods.FALLBACK_NAMES)
# Version of the NLP's transcription: decision vectors (gait libraries) of
# another version are not reused. 2: no per-node input variables in the robust
# problem, limits sampled over the whole profile, braking tail.
FORMULATION = 2
# The set point every plan holds at its apex [l0] (apex_hold_length): inside
# the range that the moves from 20 wide plans' lift-offs reach within half the
# acceleration limit (bench/apex_hold_window.py), near where plans hold the
# leg by themselves (0.72-0.77).
APEX_HOLD_LENGTH = 0.75


@dataclass(frozen=True, init=False)
class PlannerConfig:
    """How a plan is transcribed and solved: the settings every method reads,
    and each method's own (method_options: its options_type, a dataclass of
    its module, e.g. methods/robust.RobustOptions). A config answers its
    method options' fields by name as well (config.control_points), takes
    them by name (PlannerConfig(control_points=30), with_(linking="cubic")),
    the active method's first, and answers the active method's derived
    values (PlanMethod.derived: config.control_points_used).

    disturbances: the robust problem's disturbance cases (cases.CaseSpec:
        ground offset, ground stiffness and damping, start-apex error); a
        number is a ground-height case (offset [l0], positive = the ground is
        higher than expected, a step up). The nominal case is always case 0.
    nodes: collocation nodes in (descending flight, stance, ascending flight).
    collocation: body dynamics in stance by the paper's trapezoidal rule or by
        Hermite-Simpson (flight is ballistic, which the trapezoidal rule
        integrates exactly, so flight always uses it).
    fixed_start_leg: start from a given leg state (r0, r0') instead of a free
        one that the nominal step must return to (periodic leg). plan_step
        sets it from its leg argument (given: True, none: False).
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
    quasi_newton_warm_iter: a warm start of a method with quick_warm (robust)
        first runs IPOPT with an L-BFGS Hessian for at most this many
        iterations, then, if that has not converged, with the exact Hessian
        (0: exact Hessian only). The robust problem has no cost, so its
        multipliers, and with them the Lagrangian Hessian, are near zero at a
        solution: evaluating it buys little there.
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

    method: str = field(default=METHOD_NAMES[0], metadata=NLP_FIELD)
    disturbances: tuple = DEFAULT_DISTURBANCES
    nodes: tuple = field(default=(12, 24, 12), metadata=NLP_FIELD)
    collocation: str = field(default="hermite_simpson", metadata=NLP_FIELD)
    fixed_start_leg: bool = field(default=False, metadata=NLP_FIELD)
    model: ModelParams = field(default_factory=ModelParams, metadata=NLP_FIELD)
    limits: GaitLimits = field(default_factory=GaitLimits, metadata=NLP_FIELD)
    tail_brake: float = field(default=1.0, metadata=NLP_FIELD)
    apex_leg_hold: bool = True
    apex_hold_length: float = APEX_HOLD_LENGTH
    start_hold: float = 0.15
    formulation: int = field(default=FORMULATION, metadata=NLP_FIELD)
    quasi_newton_warm_iter: int = field(default=25, metadata=SOLVER_FIELD)
    newton_warm_steps: int = 8
    chord_steps: int = 16
    stop_when_feasible: bool = True
    tol: float = field(default=1e-9, metadata=SOLVER_FIELD)
    max_iter: int = field(default=500, metadata=SOLVER_FIELD)
    max_wall_time: float = field(default=30.0, metadata=SOLVER_FIELD)
    # The start and goal apexes a request may name (robot.RobotDescription's
    # apex ranges); checked before any solve, not part of the NLP.
    apex_limits: RequestLimits = field(default_factory=RequestLimits)
    # (method name, its options) where they differ from the method's
    # defaults, by name: options_for(name) answers every method's.
    method_options: tuple = ()

    def __init__(self, **values):
        """Every field by name; a method option's name (control_points)
        sets that option, of the active method if it has it, else of the
        first method that does (TypeError for a name nobody has)."""
        own = {f.name for f in fields(PlannerConfig)}
        for f in fields(PlannerConfig):
            if f.name in values:
                value = values.pop(f.name)
            elif f.default is not MISSING:
                value = f.default
            else:
                value = f.default_factory()
            object.__setattr__(self, f.name, value)
        settings = {name: opts for name, opts in _settings_items(self.method_options)}
        for name, value in values.items():
            method = _method_with_option(self.method, name)
            if method is None or name in own:
                raise TypeError(f"PlannerConfig got an unknown setting {name!r}")
            opts = settings.get(method.name, method.options_type())
            settings[method.name] = replace(opts, **{name: value})
        object.__setattr__(self, "method_options", _normalised(settings))
        self.__post_init__()

    def __getattr__(self, name):
        # Reached only for names that are no field: a method option (the
        # active method's first), or a derived value of the active method.
        if name.startswith("_") or name in _FIELD_NAMES:
            raise AttributeError(name)
        method = _method_with_option(self.method, name)
        if method is not None:
            return getattr(self.options_for(method.name), name)
        active = _method_or_none(self.method)
        if active is not None and name in active.derived:
            return getattr(active, name)(self)
        raise AttributeError(f"PlannerConfig has no setting {name!r}")

    def options_for(self, method: str):
        """The options of that method (its options_type), its defaults where
        this config sets none."""
        for name, opts in self.method_options:
            if name == method:
                return opts
        return method_of(method).options_type()

    @property
    def options(self):
        """The active method's options."""
        return self.options_for(self.method)

    def __post_init__(self):
        # Sequences given as lists still make a hashable config (the cache keys).
        object.__setattr__(self, "nodes", tuple(self.nodes))
        object.__setattr__(self, "disturbances", tuple(map(coerce, self.disturbances)))

    def validate(self) -> None:
        self.model.validate()
        self.limits.validate(self.model)
        self.apex_limits.validate()
        method_of(self.method)  # ValueError for an unknown one
        for _name, opts in self.method_options:
            opts.validate(self)
        if self.collocation not in COLLOCATION_SCHEMES:
            raise ValueError(
                f"unknown collocation {self.collocation!r}; use one of {COLLOCATION_SCHEMES}"
            )
        if len(self.nodes) != 3 or any(int(n) != n or n < 3 or n > 400 for n in self.nodes):
            raise ValueError(f"nodes must be three integers in [3, 400], got {self.nodes!r}")
        for spec in self.disturbances:
            spec.validate()
        if not 0 <= self.quasi_newton_warm_iter <= 1000:
            raise ValueError(
                f"quasi_newton_warm_iter must be in [0, 1000], got {self.quasi_newton_warm_iter}"
            )
        if not 0 <= self.newton_warm_steps <= 100:
            raise ValueError(f"newton_warm_steps must be in [0, 100], got {self.newton_warm_steps}")
        if not 0 <= self.chord_steps <= 100:
            raise ValueError(f"chord_steps must be in [0, 100], got {self.chord_steps}")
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
    def shares_touchdowns(self) -> bool:
        """Whether some case touches down with an earlier one (and so meets
        its goal within a slack: the problem then has a cost of its own)."""
        return self.own_touchdown_cases < len(self.cases)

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
        """Its record (plan and library files, the solver process's jobs):
        every field, and every method's options by method name."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "method_options"}
        d["model"], d["limits"] = asdict(self.model), asdict(self.limits)
        d["apex_limits"] = {k: list(v) for k, v in asdict(self.apex_limits).items()}
        d["disturbances"] = [c.to_dict() for c in self.disturbances]
        d["nodes"] = list(self.nodes)
        d["method_options"] = {m: asdict(self.options_for(m)) for m in METHODS_BY_NAME}
        return d

    @classmethod
    def from_dict(cls, d: dict) -> PlannerConfig:
        """The config of a to_dict record, or of one written before the
        methods held their options (those fields flat beside the others)."""
        d = dict(d)
        d["model"] = ModelParams(**d.get("model", {}))
        d["limits"] = GaitLimits(**d.get("limits", {}))
        limits = d.get("apex_limits", {})
        d["apex_limits"] = RequestLimits(**{k: tuple(v) for k, v in limits.items()})
        # Written before cases were specs: "offsets", ground-height cases.
        d["disturbances"] = tuple(d.get("disturbances", d.pop("offsets", DEFAULT_OFFSETS)))
        d.pop("offsets", None)
        d["nodes"] = tuple(d.get("nodes", (12, 24, 12)))
        d.setdefault("formulation", 1)  # written before the field existed
        # A method this version does not know: its options are left out.
        records = d.pop("method_options", None) or {}
        d["method_options"] = tuple(
            (name, method_of(name).options_type.from_dict(record))
            for name, record in records.items()
            if name in METHODS_BY_NAME
        )
        return cls(**d)


_FIELD_NAMES = frozenset(f.name for f in fields(PlannerConfig))


def _method_or_none(name: str):
    try:
        return method_of(name)
    except ValueError:
        return None


def _method_with_option(active: str, name: str):
    """The method whose options have that field: the active one first."""
    first = _method_or_none(active)
    for method in ((first,) if first else ()) + tuple(METHODS_BY_NAME.values()):
        if name in method.options_type.field_names():
            return method
    return None


def _settings_items(value) -> tuple:
    return tuple(value.items()) if isinstance(value, dict) else tuple(value)


def _normalised(settings: dict) -> tuple:
    """(name, options) pairs, by name, of the options that differ from their
    method's defaults: equal configs compare and hash equal."""
    return tuple(
        (name, opts)
        for name, opts in sorted(settings.items())
        if opts != method_of(name).options_type()
    )


def _values(config: PlannerConfig, role: str) -> tuple:
    """The key values of the fields of that role: the config's own, then
    the active method's options' (a derived value where the field says)."""
    own = tuple(f for f in fields(config) if f.metadata.get("key") == role)
    opts = config.options
    theirs = tuple(f for f in fields(opts) if f.metadata.get("key") == role)
    return tuple(getattr(config, f.metadata.get("value", f.name)) for f in own) + tuple(
        getattr(config, f.metadata.get("value", f.name)) for f in theirs
    )
