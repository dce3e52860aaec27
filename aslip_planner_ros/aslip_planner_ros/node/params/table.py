"""The planner node's parameters (PLANNER_PARAMETERS), what may change while
configured, the earlier names, and their declaration and reading."""

import math

from rcl_interfaces.msg import ParameterDescriptor, ParameterType

from ...core.options import OPTION_ALIASES, OPTIONS
from ..convert import APEX_FRAMES
from .descriptors import (
    SI_NAMES,
    SI_OPTIONS,
    TRAJECTORY_PARAMETERS,
    _float,
    _int,
    _option_parameter,
    _si_parameter,
)
from .robot import robot_parameters

# Core options the node takes in SI in the robot group (params/robot.py) only.
ROBOT_OPTIONS = frozenset(
    {"setpoint_min", "setpoint_max", "rate_limit", "apex_height_range", "apex_speed_range"}
)
PLANNER_PARAMETERS = {
    **{
        opt.name: _option_parameter(opt)
        for opt in OPTIONS
        if opt.name not in SI_NAMES and opt.name not in ROBOT_OPTIONS
    },
    **{name: _si_parameter(*row) for name, row in SI_OPTIONS.items()},
    **TRAJECTORY_PARAMETERS,
    "leg_length": (1.0, _float(0.05, 10.0, "l0: maximum set-point length [m]")),
    "mass": (1.0, _float(0.01, 1000.0, "body mass [kg]")),
    "gravity": (9.81, _float(0.1, 100.0, "gravitational acceleration [m/s^2]")),
    **robot_parameters(),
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
