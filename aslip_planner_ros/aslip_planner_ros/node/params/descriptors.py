"""Parameter descriptors: ranges and texts, the core options' parameters, the
SI ones and the trajectory names."""

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from ...core.options import OPTIONS, Option
from ..convert import DEFAULT_NAMES, TrajectoryNames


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
