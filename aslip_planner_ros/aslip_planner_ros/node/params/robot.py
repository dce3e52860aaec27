"""The robot group (robot.*): a robot's leg in SI, the same parameters on
the planner and the simulator, read into a core.robot.RobotDescription.

Each robot.* value 0 (or [0.0, 0.0]) leaves the value to the parameters
before the group: leg_length, mass and gravity (SI), stiffness, damping and
accel_limit (nondimensional); giving a value both ways, differently, is
refused. config/robot_*.yaml describe robots with this group.
"""

from __future__ import annotations

import math

from ...core.model import ModelParams
from ...core.robot import RobotDescription
from .descriptors import _float

ROBOT_PARAMETERS = {
    "robot.leg_length": (0.0, _float(0.0, 10.0, "l0: the longest set point [m]; 0 = leg_length")),
    "robot.mass": (0.0, _float(0.0, 1000.0, "body mass [kg]; 0 = mass")),
    "robot.gravity": (0.0, _float(0.0, 100.0, "[m/s^2]; 0 = gravity")),
    "robot.stiffness": (
        0.0,
        _float(0.0, 1.0e7, "leg spring stiffness [N/m]; 0 = stiffness [m g / l0]"),
    ),
    "robot.damping": (
        0.0,
        _float(0.0, 1.0e5, "leg damping [N s/m]; 0 = damping [m sqrt(g / l0)]"),
    ),
    "robot.setpoint_range": ([0.0, 0.0], None),
    "robot.setpoint_rate_limit": (0.0, _float(0.0, 100.0, "|r0'| limit [m/s]; 0 = none")),
    "robot.setpoint_accel_limit": (
        0.0,
        _float(0.0, 1000.0, "|r0''| limit [m/s^2]; 0 = accel_limit [g]"),
    ),
    "robot.apex_height_range": ([0.0, 0.0], None),
    "robot.apex_speed_range": ([0.0, 0.0], None),
}
_RANGE_TEXTS = {
    "robot.setpoint_range": "shortest and longest set point [m]; [0, 0] = 0.5 l0 and l0",
    "robot.apex_height_range": "apex heights a request may name [m]; [0, 0] = 0.75 l0 to 2 l0",
    "robot.apex_speed_range": "apex speeds a request may name [m/s]; [0, 0] = 0 to 3 sqrt(g l0)",
}


def robot_parameters() -> dict:
    """name: (default, descriptor) of the group."""
    from rcl_interfaces.msg import ParameterDescriptor

    return {
        name: (default, descriptor or ParameterDescriptor(description=_RANGE_TEXTS[name]))
        for name, (default, descriptor) in ROBOT_PARAMETERS.items()
    }


# robot.* name: (the parameter before the group, how it becomes SI)
_BEFORE = {
    "leg_length": "leg_length",
    "mass": "mass",
    "gravity": "gravity",
    "stiffness": "stiffness",
    "damping": "damping",
    "setpoint_accel_limit": "accel_limit",
}


def robot_from(g: dict, defaults: dict) -> RobotDescription:
    """The robot of parameter values g by name (the group, and the names
    before it); defaults: those names' declared defaults. ValueError where a
    value is given both ways, differently, or describes no robot."""
    for field, before in _BEFORE.items():
        group = float(g[f"robot.{field}"])
        if group and not math.isclose(float(g[before]), float(defaults[before])):
            raise ValueError(
                f"robot.{field} and {before} both set: give one ({before} is "
                f"{'SI' if field in ('leg_length', 'mass', 'gravity') else 'nondimensional'})"
            )
    l0 = float(g["robot.leg_length"]) or float(g["leg_length"])
    mass = float(g["robot.mass"]) or float(g["mass"])
    gravity = float(g["robot.gravity"]) or float(g["gravity"])
    robot = RobotDescription(
        leg_length=l0,
        mass=mass,
        gravity=gravity,
        stiffness=float(g["robot.stiffness"]),
        damping=float(g["robot.damping"]),
        setpoint_range=_pair(g, "robot.setpoint_range"),
        setpoint_rate_limit=float(g["robot.setpoint_rate_limit"]),
        setpoint_accel_limit=float(g["robot.setpoint_accel_limit"]),
        apex_height_range=_pair(g, "robot.apex_height_range"),
        apex_speed_range=_pair(g, "robot.apex_speed_range"),
    )
    robot.validate(base_model(g))
    return robot


def base_model(g: dict) -> ModelParams:
    """The nondimensional model of the names before the group."""
    return ModelParams(
        stiffness=float(g["stiffness"]),
        damping=float(g["damping"]),
        accel_max=float(g["accel_limit"]),
    )


def _pair(g: dict, name: str) -> tuple:
    value = list(g[name])
    if len(value) != 2:
        raise ValueError(f"{name} must be [low, high], got {value}")
    return tuple(float(v) for v in value)
