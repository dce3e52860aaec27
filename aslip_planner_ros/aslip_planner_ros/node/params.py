"""Planner node parameters: declarations with descriptors and ranges, and the
core settings they map to. Defaults match config/planner.yaml."""

from __future__ import annotations

import math
from dataclasses import dataclass

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from ..core.clock import timing
from ..core.clock.prediction import Tolerance
from ..core.config import FALLBACKS, PlannerConfig
from ..core.model import Units
from ..core.options import OPTION_ALIASES, OPTIONS, Option, config_from
from ..core.solve.sequence import StepBounds
from .convert import APEX_FRAMES, DEFAULT_NAMES, TrajectoryNames


def _float(lo, hi, text, read_only=False):
    return ParameterDescriptor(
        description=text,
        floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi)],
        read_only=read_only,
    )


def _int(lo, hi, text):
    return ParameterDescriptor(
        description=text, integer_range=[IntegerRange(from_value=lo, to_value=hi)]
    )


def _option_parameter(opt: Option):
    """(default, descriptor) of a core option (core.options.OPTIONS)."""
    default = NODE_DEFAULTS.get(opt.name, opt.default)
    text = opt.description()
    if isinstance(default, tuple):
        # A parameter file cannot type an empty list: [""] is none of strings.
        default = list(default) or ([""] if opt.element_type is str else default)
        if default == [""]:
            text += ' ([""] = none)'
    if opt.bounds is None:
        return default, ParameterDescriptor(description=text)
    lo, hi = opt.bounds
    make = _int if isinstance(opt.default, int) else _float
    return default, make(lo, hi, text)


# Where the node's default differs from the core's: a planner node answers
# within seconds (the core's 30 s suits studies).
NODE_DEFAULTS = {"solve_time_limit": 10.0}

# Core options the node takes in SI under another name: parameter ->
# (option, Units kind, text). The core's options are nondimensional ([m g],
# [l0]); a robot's limits are known in N and m. Their nondimensional names
# are refused (RENAMED_PARAMETERS), not taken in another unit.
SI_OPTIONS = {
    "gait_limits.max_leg_force": ("max_leg_force", "force", "peak leg force [N]"),
    "gait_limits.min_leg_length": ("min_leg_length", "length", "shortest leg in stance [m]"),
    "gait_limits.max_compression": (
        "max_compression",
        "length",
        "largest spring compression [m]",
    ),
    "gait_limits.apex_leg_length": (
        "apex_leg_length",
        "length",
        "preferred set point at the goal apex [m] (a cost, not a bound)",
    ),
}
SI_NAMES = {option: name for name, (option, _kind, _text) in SI_OPTIONS.items()}
_SI_BOUNDS = {"force": (0.0, 1.0e6), "length": (0.0, 10.0)}


def _si_parameter(option: str, kind: str, text: str):
    default = next(o.default for o in OPTIONS if o.name == option)
    if default != 0:  # an SI default would depend on the units
        raise AssertionError(f"{option}: SI parameters need the default 0 (none)")
    return 0.0, _float(*_SI_BOUNDS[kind], f"gait limit: {text}; 0 = none")


# The names of the trajectories' joints and the touchdown angle's sign
# (convert.TrajectoryNames); the simulator takes the same parameters.
TRAJECTORY_PARAMETERS = {
    "setpoint_joint": (
        DEFAULT_NAMES.setpoint_joint,
        ParameterDescriptor(
            description="joint name of setpoint_trajectory (the leg's set-point length [m])"
        ),
    ),
    "touchdown_joint": (
        DEFAULT_NAMES.touchdown_joint,
        ParameterDescriptor(
            description="joint name of touchdown_schedule (the leg's touchdown angle [rad])"
        ),
    ),
    "touchdown_angle_convention": (
        DEFAULT_NAMES.angle_convention,
        ParameterDescriptor(
            description="sign of the published touchdown angle: foot_ahead (positive = foot "
            "ahead of the body, the core's) | rep103 (a positive rotation about y, x forward "
            "and z up: positive = foot behind)"
        ),
    ),
}


def trajectory_names(g: dict) -> TrajectoryNames:
    """The TrajectoryNames of parameter values by name; ValueError if they do
    not fit."""
    names = TrajectoryNames(
        str(g["setpoint_joint"]), str(g["touchdown_joint"]), str(g["touchdown_angle_convention"])
    )
    names.validate()
    return names


PLANNER_PARAMETERS = {
    **{opt.name: _option_parameter(opt) for opt in OPTIONS if opt.name not in SI_NAMES},
    **{name: _si_parameter(*row) for name, row in SI_OPTIONS.items()},
    **TRAJECTORY_PARAMETERS,
    "leg_length": (1.0, _float(0.05, 10.0, "l0: maximum set-point length [m]")),
    "mass": (1.0, _float(0.01, 1000.0, "body mass [kg]")),
    "gravity": (9.81, _float(0.1, 100.0, "gravitational acceleration [m/s^2]")),
    "multi_step": (
        True,
        ParameterDescriptor(
            description="plan towards a goal beyond step_bounds (or one no single step reaches) "
            "through intermediate apexes; the answer is the first step (statistics.steps_to_goal)"
        ),
    ),
    "step_bounds": (
        [0.15, 0.6],
        ParameterDescriptor(
            description="largest one-step change of apex height [l0] and speed [sqrt(g l0)]"
        ),
    ),
    "time_budget": (
        0.0,
        _float(
            -1.0,
            600.0,
            "time for one plan call [s]; 0 = the touchdown deadline: the earliest touchdown "
            "of the start's leg state (a straight leg at its set point) on the highest case "
            "ground, less 0.02 s (core.clock.timing), none when the start carries no leg state "
            "(no plan is in force yet); < 0 = no limit",
        ),
    ),
    "prepare_next": (
        True,
        ParameterDescriptor(
            description="after each answer, plan the next step in the background from the apex "
            "and leg state the plan predicts, towards the latest goal; a request that meets "
            "the prediction (prediction_tolerance) is answered with it at once"
        ),
    ),
    "prepare_ahead": (
        2,
        _int(
            1,
            3,
            "with prepare_next: how many steps are kept prepared; each one after the first "
            "is solved from the apex the one before it predicts, as soon as that one is "
            "solved, so a slow solve (a new pair of apexes, a busy machine) has about this "
            "many steps' time",
        ),
    ),
    "prediction_tolerance": (
        [0.005, 0.001, 1e-6],
        ParameterDescriptor(
            description="largest difference between a request and the prepared prediction: "
            "apex height [m], apex speed [m/s], leg set point and its rate [m, m/s]"
        ),
    ),
    "fallback": (
        "none",
        ParameterDescriptor(
            description="plan answered when the robust one is not ready within the budget: "
            "none | min_effort | library (flagged as not robust)"
        ),
    ),
    "apex_vz_tolerance": (0.05, _float(0.0, 10.0, "largest |vz| accepted as an apex [m/s]")),
    "apex_frames": (
        list(APEX_FRAMES),
        ParameterDescriptor(
            description="frames a request's start and goal ApexState may name ('' = none "
            "given); others are answered INVALID_FRAME"
        ),
    ),
    # Read at start-up only: read-only, so that a change is refused, not ignored.
    "diagnostics_rate": (
        2.0,
        _float(0.1, 100.0, "diagnostics publication rate [Hz]; set at launch", read_only=True),
    ),
    "warm_up": (
        True,
        ParameterDescriptor(
            description="build every solver when configured (else on first use); set at launch",
            read_only=True,
        ),
    ),
    "solver_reserve": (
        False,
        ParameterDescriptor(
            description="keep a second solver process warm beside the serving one, to serve "
            "at once should that one die (else its replacement's warm-up leaves nothing "
            "solved for its duration; costs a second process's memory); set at launch",
            read_only=True,
        ),
    ),
    "autostart": (
        False,
        ParameterDescriptor(
            description="configure and activate at start-up (else wait for lifecycle "
            "transitions); set at launch",
            read_only=True,
        ),
    ),
    "plan_from_leg_state": (
        True,
        ParameterDescriptor(
            description="plan from the start apex's leg state when it carries one (finite "
            "leg_setpoint and rate), so the plan continues the previous one; else a free leg"
        ),
    ),
    # Files: set at launch only (read-only parameters), so that no caller on
    # the domain chooses what the node reads or writes (docs/reliability.md, threat model).
    "library": (
        "",
        ParameterDescriptor(
            description="gait library file for warm starts ('' = cold solves only); a regular "
            "file, or with library_learn a new one in an existing directory; set at launch",
            read_only=True,
        ),
    ),
    "library_learn": (
        False,
        ParameterDescriptor(
            description="add every plan solved cold to the library file (created if missing; "
            "rewritten atomically, never over a file that replaced it); set at launch",
            read_only=True,
        ),
    ),
}

# What may change while the node is configured (inactive or active): the
# others shape the NLP, the model or the units, which the solver process
# built at configure, and change only while unconfigured (cleanup, set,
# configure). The files never change after launch.
LIVE_PARAMETERS = frozenset(
    {
        "method",
        "time_budget",
        "fallback",
        "prepare_next",
        "prepare_ahead",
        "prediction_tolerance",
        "apex_vz_tolerance",
        "plan_from_leg_state",
        "multi_step",
        "step_bounds",
        "apex_frames",
        *TRAJECTORY_PARAMETERS,
    }
)


# Earlier names of parameters (core.options.OPTION_ALIASES), and names the node
# no longer takes (the gait limits moved to SI under gait_limits.* in 0.10).
# Each is declared with NaN for "not set" ([NaN] for a list: a params file
# cannot type an empty list), so that every listed parameter has a value
# (GetParameters, and so `ros2 param dump`, answers nothing at all when one
# has none) and a dump loads back. An alias that is set stands for its new
# name; a renamed one that is set is refused with the name to use.
NOT_SET = math.nan
ALIAS_PARAMETERS = {
    old: ParameterDescriptor(
        description=f"the name of {new} before 0.9 (an alias: set, it stands for {new}; "
        "[.nan] = not set)",
        type=ParameterType.PARAMETER_DOUBLE_ARRAY,
    )
    for old, new in OPTION_ALIASES.items()
}
RENAMED_PARAMETERS = {
    option: ParameterDescriptor(
        description=f"replaced by {name} (in SI); refused when set (.nan = not set)",
        type=ParameterType.PARAMETER_DOUBLE,
    )
    for option, name in SI_NAMES.items()
}


def declare_planner_parameters(node) -> None:
    for name, (default, descriptor) in PLANNER_PARAMETERS.items():
        node.declare_parameter(name, default, descriptor)
    for name, descriptor in ALIAS_PARAMETERS.items():
        node.declare_parameter(name, [NOT_SET], descriptor)
    for name, descriptor in RENAMED_PARAMETERS.items():
        node.declare_parameter(name, NOT_SET, descriptor)


def is_set(value) -> bool:
    """Whether an alias or renamed parameter's value says anything (not NaN,
    not a list of NaN alone, not empty)."""
    if value is None:
        return False
    if isinstance(value, float):
        return not math.isnan(value)
    try:
        return any(not (isinstance(v, float) and math.isnan(v)) for v in value)
    except TypeError:  # any other value is set (and refused where it does not fit)
        return True


def parameter_values(node) -> dict:
    """The planner's parameters by name (their current values; an alias or a
    renamed parameter that is not set is absent)."""
    values = {name: node.get_parameter(name).value for name in PLANNER_PARAMETERS}
    for name in ALIAS_PARAMETERS.keys() | RENAMED_PARAMETERS.keys():
        value = node.get_parameter(name).value
        if is_set(value):
            values[name] = value
    return values


@dataclass(frozen=True)
class PlannerSettings:
    config: PlannerConfig
    units: Units
    apex_vz_tolerance: float
    library: str = ""
    time_budget: float = 0.0  # the parameter: 0 = descending flight, < 0 = none
    fallback: str = "none"
    library_learn: bool = False
    plan_from_leg_state: bool = True
    step_bounds: tuple | None = (0.15, 0.6)  # None: every goal is asked of one step
    prepare_next: bool = True
    prepare_ahead: int = 2  # steps kept prepared
    prediction_tolerance: Tolerance = Tolerance()  # nondimensional
    apex_frames: tuple = APEX_FRAMES  # frames a request's apexes may name
    names: TrajectoryNames = DEFAULT_NAMES  # the trajectories' joints and angle sign

    def budget_s(
        self, start_height: float, time_budget: float | None = None, leg=None
    ) -> float | None:
        """Seconds for a plan call from an apex at start_height [l0] with the
        actuator's leg = (r0, r0') (nondimensional, or None); time_budget (the
        request's) in place of the parameter when given."""
        value = self.time_budget if time_budget is None else time_budget
        check_time_budget(value)
        if value < 0:
            return None
        if value > 0:
            return value
        if leg is None:  # no plan in force: no touchdown to be late for
            return None
        config = self.config
        highest = max(0.0, *(-spec.drop for spec in config.cases))
        t = timing.earliest_touchdown(start_height, leg, highest, config.model)
        left = self.units.to_si(t, "time") - timing.TOUCHDOWN_MARGIN_S
        return max(left, timing.MIN_DEADLINE_S)


# The longest time budget taken [s]: one step lasts about a second, and a
# budget far beyond any solve is no budget (a negative value says so).
MAX_TIME_BUDGET_S = 3600.0


def check_time_budget(value: float) -> None:
    """ValueError unless value is a time budget the node can keep (finite, at
    most MAX_TIME_BUDGET_S; negative = none)."""
    if not math.isfinite(value) or value > MAX_TIME_BUDGET_S:
        raise ValueError(
            f"time_budget must be finite and at most {MAX_TIME_BUDGET_S:g} s "
            f"(negative: no limit), got {value}"
        )


def planner_settings(node) -> PlannerSettings:
    """Read the parameters into core settings; ValueError if they do not fit."""
    return settings_from(parameter_values(node))


def settings_from(g: dict) -> PlannerSettings:
    """Core settings from parameter values by name; ValueError if they do not
    fit (the check of every parameter update and of configure)."""
    renamed = sorted(name for name in RENAMED_PARAMETERS if is_set(g.get(name)))
    if renamed:
        raise ValueError(
            "; ".join(
                f"parameter {old} [{_OLD_UNITS[SI_OPTIONS[SI_NAMES[old]][1]]}] was replaced by "
                f"{SI_NAMES[old]} [{_SI_UNITS[SI_OPTIONS[SI_NAMES[old]][1]]}]: set that instead"
                for old in renamed
            )
        )
    units = Units(leg_length=g["leg_length"], mass=g["mass"], gravity=g["gravity"])
    units.validate()
    options = {k: v for k, v in g.items() if k not in ALIAS_PARAMETERS or is_set(v)}
    for name, (option, kind, _text) in SI_OPTIONS.items():
        options[option] = units.from_si(float(g[name]), kind)
    config = config_from(options)
    if not config.disturbances:
        # A request may ask for a robust plan whatever the method parameter says,
        # and one without its cases would be the nominal plan alone.
        raise ValueError("the robust case set is empty: give at least one ground offset")
    check_time_budget(float(g["time_budget"]))
    if g["fallback"] not in FALLBACKS:
        raise ValueError(f"fallback must be one of {FALLBACKS}, got {g['fallback']!r}")
    if g["library_learn"] and not g["library"]:
        raise ValueError("library_learn needs a library file (parameter library)")
    if len(g["step_bounds"]) != 2:
        raise ValueError(f"step_bounds must be [height, speed], got {list(g['step_bounds'])}")
    bounds = StepBounds(*(float(v) for v in g["step_bounds"]))
    bounds.validate()
    tol = [float(v) for v in g["prediction_tolerance"]]
    if len(tol) != 3 or not all(math.isfinite(v) and v >= 0 for v in tol):
        raise ValueError(
            "prediction_tolerance must be three finite numbers >= 0 [m, m/s, m], "
            f"got {list(g['prediction_tolerance'])}"
        )
    tolerance = Tolerance(
        units.from_si(tol[0], "length"),
        units.from_si(tol[1], "speed"),
        units.from_si(tol[2], "length"),
        units.from_si(tol[2], "speed"),
    )
    return PlannerSettings(
        config,
        units,
        float(g["apex_vz_tolerance"]),
        str(g["library"]),
        float(g["time_budget"]),
        str(g["fallback"]),
        bool(g["library_learn"]),
        bool(g["plan_from_leg_state"]),
        (bounds.height, bounds.speed) if g["multi_step"] else None,
        bool(g["prepare_next"]),
        int(g["prepare_ahead"]),
        tolerance,
        _frames(g["apex_frames"]),
        trajectory_names(g),
    )


_OLD_UNITS = {"force": "m g", "length": "l0"}
_SI_UNITS = {"force": "N", "length": "m"}


def _frames(values) -> tuple:
    frames = tuple(str(v) for v in values)
    if not frames:
        raise ValueError("apex_frames must name at least one frame ('' for none given)")
    return frames
