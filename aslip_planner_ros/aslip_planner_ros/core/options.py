"""The planner's settings a user names, as data: one table (OPTIONS) behind
the planner node's parameters (node/params/ declares them from it), the
command line's flags (cli/options.py adds them from it) and the one
PlannerConfig both build (config_from). A new setting of the core is one row
here (and its field, where the core has none yet).

Values are nondimensional (leg units, model.py) unless the text says
otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from .cases import CASE_SETS, CaseSetOptions, case_set, dedupe, parse_case
from .config import COLLOCATION_SCHEMES, PlannerConfig
from .gait import GaitLimits
from .methods import METHOD_NAMES, METHODS
from .model import ModelParams
from .requests import RequestLimits
from .setpoint import LINKING_METHODS

_CONFIG, _MODEL, _CASES, _LIMITS = PlannerConfig(), ModelParams(), CaseSetOptions(), GaitLimits()
_APEX = RequestLimits()


@dataclass(frozen=True)
class Option:
    """One named setting.

    target: where config_from puts it, "<part>.<field>" with part config
        (PlannerConfig, whose methods' options count as its fields), model
        (ModelParams), cases (CaseSetOptions), limits (GaitLimits) or apex
        (requests.RequestLimits, the config's apex_limits);
        "case_set" names the case set the cases come from, "extra_cases"
        lists cases added to it (cases.parse_case).
    default: its value when not given (the core's own default); a tuple is
        a list of numbers of its elements' type (of size elements when size).
    bounds: (low, high) of a number; choices: the values a string may take.
    group: the command line's help group of its flag.
    """

    name: str
    target: str
    default: object
    text: str
    bounds: tuple | None = None
    choices: tuple = ()
    size: int = 0
    group: str = "plan"
    metavar: object = None  # the command line's name of its value(s)
    element: type | None = None  # a list's element type where its default is empty

    @property
    def element_type(self) -> type:
        """The type of a list option's elements."""
        return self.element or (type(self.default[0]) if self.default else float)

    def coerce(self, value):
        """The value as its default's type (sequences as tuples)."""
        if isinstance(self.default, tuple):
            return tuple(self.element_type(v) for v in value)
        return type(self.default)(value)

    def description(self) -> str:
        if self.choices:
            return f"{self.text}: {' | '.join(self.choices)}"
        return self.text


OPTIONS = (
    Option("method", "config.method", _CONFIG.method, "plan method", choices=METHOD_NAMES),
    Option(
        "ground_offsets",
        "cases.offsets",
        _CASES.offsets,
        "ground-height offsets of the robust cases [l0], positive = higher than expected",
        group="robust cases (core.cases)",
        metavar="D",
    ),
    Option(
        "case_set",
        "case_set",
        CASE_SETS[0],
        "robust cases: height (the paper's), height+impedance (and soft ground), all (and "
        "start-speed errors)",
        choices=CASE_SETS,
        group="robust cases (core.cases)",
    ),
    Option(
        "cases",
        "extra_cases",
        (),
        "robust cases added to the case set, each name=value,... of any disturbance "
        "kind's parameters (core.disturbances), e.g. offset=0.02,ground_stiffness=40,"
        "ground_damping=0.89",
        group="robust cases (core.cases)",
        metavar="CASE",
        element=str,
    ),
    Option(
        "ground_stiffness_ratios",
        "cases.ground_stiffness_ratios",
        _CASES.ground_stiffness_ratios,
        "soft-ground cases: ground stiffness / leg stiffness",
        group="robust cases (core.cases)",
        metavar="R",
    ),
    Option(
        "ground_damping_ratio",
        "cases.ground_damping_ratio",
        _CASES.ground_damping_ratio,
        "soft-ground cases: ground damping / leg damping",
        bounds=(0.0, 100.0),
        group="robust cases (core.cases)",
    ),
    Option(
        "speed_errors",
        "cases.speed_errors",
        _CASES.speed_errors,
        "start-speed error cases [sqrt(g l0)]",
        group="robust cases (core.cases)",
        metavar="DV",
    ),
    Option(
        "linking",
        "config.linking",
        _CONFIG.linking,
        "input linking of the robust cases",
        choices=LINKING_METHODS,
        group="transcription",
    ),
    Option(
        "nodes",
        "config.nodes",
        _CONFIG.nodes,
        "collocation nodes: descending flight, stance, ascending flight",
        size=3,
        group="transcription",
        metavar=("DESCENT", "STANCE", "ASCENT"),
    ),
    Option(
        "collocation",
        "config.collocation",
        _CONFIG.collocation,
        "stance dynamics' collocation",
        choices=COLLOCATION_SCHEMES,
        group="transcription",
    ),
    Option(
        "control_points",
        "config.control_points",
        _CONFIG.control_points,
        "shared control points of the robust input "
        "(0 = 4 per case of its own touchdown, at least 20)",
        bounds=(0, 200),
        group="transcription",
    ),
    Option(
        "case_goal_tolerance",
        "config.case_goal_tolerance",
        _CONFIG.case_goal_tolerance,
        "how closely each disturbance case of its own touchdown meets the goal apex, "
        "height [l0] and speed [sqrt(g l0)] (0 = exactly; -1 = exactly up to 5 such "
        "cases, 3e-4 beyond)",
        bounds=(-1.0, 0.01),
        group="transcription",
    ),
    Option(
        "touchdown_curvature",
        "config.touchdown_curvature",
        _CONFIG.touchdown_curvature,
        "the largest curvature of the touchdown angle over the ground-height cases' drops "
        "[rad/l0^2] (0 = none); keeps the plan accurate between its cases",
        bounds=(0.0, 100.0),
        group="transcription",
    ),
    Option(
        "thinned_seed_above",
        "config.thinned_seed_above",
        _CONFIG.thinned_seed_above,
        "a cold robust solve of a longer ground-height chain starts from the plan of "
        "every other case of it (0 = never; 5 measured: a 9-case median 2.3-2.5x the "
        "5-case one instead of 3.1x, a longer 95th percentile)",
        bounds=(0, 200),
        group="transcription",
    ),
    Option(
        "gain_terms",
        "config.gain_terms",
        _CONFIG.gain_terms,
        "robust_feedback: Bernstein coefficients of each stance feedback gain over the "
        "time since touchdown (1 = constant gains; 4 met 5e-3 on soft ground at 2x the "
        "leg's stiffness where constant gains did not)",
        bounds=(1, 20),
        group="transcription",
    ),
    Option(
        "twin_goal_tolerance",
        "config.twin_goal_tolerance",
        _CONFIG.twin_goal_tolerance,
        "robust_feedback: how closely each case that touches down with an earlier one "
        "(soft ground, start-speed errors) meets the goal apex, in height and speed",
        bounds=(1e-6, 0.1),
        group="transcription",
    ),
    Option(
        "stiffness",
        "model.stiffness",
        _MODEL.stiffness,
        "leg stiffness [m g / l0]",
        bounds=(1.0, 200.0),
        group="model",
    ),
    Option(
        "damping",
        "model.damping",
        _MODEL.damping,
        "leg damping [m sqrt(g / l0)]",
        bounds=(0.001, 20.0),
        group="model",
    ),
    Option(
        "accel_limit",
        "model.accel_max",
        _MODEL.accel_max,
        "|r0''| limit [g]",
        bounds=(0.1, 50.0),
        group="model",
    ),
    Option(
        "setpoint_min",
        "model.r0_min",
        _MODEL.r0_min,
        "shortest set point [l0]",
        bounds=(0.05, 0.99),
        group="model",
    ),
    Option(
        "setpoint_max",
        "model.r0_max",
        _MODEL.r0_max,
        "longest set point [l0] (l0 is the longest the leg has: at most 1)",
        bounds=(0.1, 1.0),
        group="model",
    ),
    Option(
        "rate_limit",
        "model.rate_max",
        _MODEL.rate_max,
        "|r0'| limit [sqrt(g l0)] (0 = none)",
        bounds=(0.0, 50.0),
        group="model",
    ),
    Option(
        "apex_height_range",
        "apex.height",
        _APEX.height,
        "apex heights a request may name [l0]",
        size=2,
        group="model",
        metavar=("LOW", "HIGH"),
    ),
    Option(
        "apex_speed_range",
        "apex.speed",
        _APEX.speed,
        "apex speeds a request may name [sqrt(g l0)]",
        size=2,
        group="model",
        metavar=("LOW", "HIGH"),
    ),
    Option(
        "max_leg_force",
        "limits.max_leg_force",
        _LIMITS.max_leg_force,
        "gait limit: peak leg force [m g]; 0 = none",
        bounds=(0.0, 100.0),
        group="gait limits (core.gait)",
    ),
    Option(
        "min_leg_length",
        "limits.min_leg_length",
        _LIMITS.min_leg_length,
        "gait limit: shortest leg in stance [l0]; 0 = none",
        bounds=(0.0, 1.0),
        group="gait limits (core.gait)",
    ),
    Option(
        "max_compression",
        "limits.max_compression",
        _LIMITS.max_compression,
        "gait limit: largest spring compression [l0]; 0 = none",
        bounds=(0.0, 1.0),
        group="gait limits (core.gait)",
    ),
    Option(
        "apex_leg_length",
        "limits.apex_leg_length",
        _LIMITS.apex_leg_length,
        "preferred set point at the goal apex [l0] (a cost); 0 = none",
        bounds=(0.0, 1.0),
        group="gait limits (core.gait)",
    ),
    Option(
        "apex_hold_length",
        "config.apex_hold_length",
        _CONFIG.apex_hold_length,
        "set point every plan holds at its apex [l0] (so any solved step answers its "
        "apex after any plan); 0 = where each plan has it",
        bounds=(0.0, 1.0),
        group="set point",
    ),
    Option(
        "solve_time_limit",
        "config.max_wall_time",
        _CONFIG.max_wall_time,
        "IPOPT wall-time limit per solve [s]",
        bounds=(0.001, 600.0),
        group="solver",
    ),
    Option(
        "quasi_newton_warm_iter",
        "config.quasi_newton_warm_iter",
        _CONFIG.quasi_newton_warm_iter,
        "L-BFGS iterations tried first on a robust warm start (0 = exact only)",
        bounds=(0, 1000),
        group="solver",
    ),
    Option(
        "newton_warm_steps",
        "config.newton_warm_steps",
        _CONFIG.newton_warm_steps,
        "Newton steps that correct a stored solution before any IPOPT run on a "
        "robust warm start (0 = IPOPT only)",
        bounds=(0, 100),
        group="solver",
    ),
    Option(
        "chord_steps",
        "config.chord_steps",
        _CONFIG.chord_steps,
        "chord steps with a prepared step's factorised KKT matrix that answer a "
        "request near its start, before any Newton step or IPOPT run (0 = none)",
        bounds=(0, 100),
        group="solver",
    ),
)
# Earlier names of options, still accepted (docs/design.md, "Names"): old -> new. An
# alias that is set (not empty) stands for its new name.
OPTION_ALIASES = {"disturbances": "ground_offsets"}


def config_from(options: dict) -> PlannerConfig:
    """The PlannerConfig of named options (OPTIONS, or their aliases; others
    are ignored, absent ones take their defaults), checked: ValueError if it
    does not fit. The command line and the planner node both build their
    config here."""
    given = dict(options)
    for old, new in OPTION_ALIASES.items():
        value = given.pop(old, None)
        if value is not None and (not hasattr(value, "__len__") or len(value)):
            given[new] = value
    parts = {"config": {}, "model": {}, "cases": {}, "limits": {}, "apex": {}}
    for opt in OPTIONS:
        value = opt.coerce(given.get(opt.name, opt.default))
        part, _, name = opt.target.partition(".")
        parts["config" if part in _WHOLE else part][name or part] = value
    model = ModelParams(**parts["model"])
    config = parts["config"]
    cases = case_set(config.pop("case_set"), model, CaseSetOptions(**parts["cases"]))
    # Empty entries are none (a ROS parameter file cannot type an empty list).
    extra = [parse_case(text) for text in config.pop("extra_cases") if text.strip()]
    cases = dedupe((*cases, *extra))
    config = PlannerConfig(
        disturbances=cases,
        model=model,
        limits=GaitLimits(**parts["limits"]),
        apex_limits=RequestLimits(**parts["apex"]),
        **config,
    )
    config.validate()
    return config


# Targets that are an option of their own, not a field of a part.
_WHOLE = ("case_set", "extra_cases")


def _check_targets() -> None:
    """Every target names a field (a typo fails at import, not at a request)."""
    known = {
        "config": PlannerConfig,
        "model": ModelParams,
        "cases": CaseSetOptions,
        "limits": GaitLimits,
        "apex": RequestLimits,
    }
    # A config takes its methods' options by name (PlannerConfig.__init__).
    method_fields = {n for m in METHODS.values() for n in m.options_type.field_names()}
    for opt in OPTIONS:
        part, _, name = opt.target.partition(".")
        names = {f.name for f in fields(known[part])} if part in known else set()
        if part == "config":
            names |= method_fields
        if part not in _WHOLE and name not in names:
            raise AssertionError(f"option {opt.name}: no field {opt.target}")


_check_targets()
