"""A robot's leg in SI, and the one place it becomes the core's
nondimensional model (model.Units, model.ModelParams, requests.RequestLimits).

The core's units are the robot's: l0 = its longest set point, m its mass, g
gravity (model.py). Two robots with the same nondimensional description
(k l0 / (m g), b sqrt(l0 / g) / m, the limits over l0, g and sqrt(g l0)) have
the same nondimensional plan for the same nondimensional apexes: a plan scales
with sqrt(l0 / g) in time, l0 in length, m g in force.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from .model import ModelParams, Units
from .requests import RequestLimits

# The paper's robot (Table I): the defaults of ModelParams and RequestLimits,
# for a leg of 1 m and a body of 1 kg.
PAPER_LEG_LENGTH = 1.0  # [m]
PAPER_MASS = 1.0  # [kg]
GRAVITY = 9.81  # [m/s^2]


@dataclass(frozen=True)
class RobotDescription:
    """A robot in SI. Zero (or a (0, 0) range) stands for the paper's
    nondimensional value in this robot's units."""

    leg_length: float = PAPER_LEG_LENGTH  # longest set point l0 [m]
    mass: float = PAPER_MASS  # body mass [kg]
    gravity: float = GRAVITY  # [m/s^2]
    stiffness: float = 0.0  # leg spring [N/m]; 0 = ModelParams.stiffness m g / l0
    damping: float = 0.0  # leg damper [N s/m]; 0 = ModelParams.damping m sqrt(g / l0)
    setpoint_range: tuple = (0.0, 0.0)  # [m]; (0, 0) = [r0_min, r0_max] l0 of ModelParams
    setpoint_rate_limit: float = 0.0  # |r0'| [m/s]; 0 = none
    setpoint_accel_limit: float = 0.0  # |r0''| [m/s^2]; 0 = ModelParams.accel_max g
    apex_height_range: tuple = (0.0, 0.0)  # accepted apex heights [m]; (0, 0) = RequestLimits'
    apex_speed_range: tuple = (0.0, 0.0)  # accepted apex speeds [m/s]; (0, 0) = RequestLimits'

    @property
    def units(self) -> Units:
        return Units(self.leg_length, self.mass, self.gravity)

    def validate(self, base: ModelParams = ModelParams()) -> None:
        """ValueError naming the first value that does not describe a robot
        (base: the model for the values left 0)."""
        self.units.validate()
        for name in ("stiffness", "damping", "setpoint_rate_limit", "setpoint_accel_limit"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"robot {name} must be a number >= 0 (0 = default), got {value}")
        for name in ("setpoint_range", "apex_height_range", "apex_speed_range"):
            lo, hi = _pair(name, getattr(self, name))
            if (lo, hi) != (0.0, 0.0) and not 0 <= lo < hi:
                raise ValueError(
                    f"robot {name} must be [low, high] with 0 <= low < high, got {[lo, hi]}"
                )
        lo, hi = _pair("setpoint_range", self.setpoint_range)
        if hi > self.leg_length * (1 + 1e-12):
            raise ValueError(
                f"robot setpoint_range ends at {hi:g} m, beyond leg_length {self.leg_length:g} m "
                "(the longest set point, the core's unit of length)"
            )
        self.model(base).validate()

    def model(self, base: ModelParams = ModelParams()) -> ModelParams:
        """The nondimensional model: each value given here in SI, base's for
        the rest."""
        u = self.units
        r0_min, r0_max = base.r0_min, base.r0_max
        if tuple(self.setpoint_range) != (0.0, 0.0):
            r0_min, r0_max = (u.from_si(float(v), "length") for v in self.setpoint_range)
        return ModelParams(
            stiffness=self.stiffness * u.leg_length / u.force if self.stiffness else base.stiffness,
            damping=self.damping / (u.mass * math.sqrt(u.gravity / u.leg_length))
            if self.damping
            else base.damping,
            r0_min=r0_min,
            r0_max=r0_max,
            accel_max=u.from_si(self.setpoint_accel_limit, "accel")
            if self.setpoint_accel_limit
            else base.accel_max,
            rate_max=u.from_si(self.setpoint_rate_limit, "speed")
            if self.setpoint_rate_limit
            else base.rate_max,
        )

    def request_limits(self, base: RequestLimits = RequestLimits()) -> RequestLimits:
        """The apexes accepted, nondimensional."""
        u = self.units
        height, speed = base.height, base.speed
        if tuple(self.apex_height_range) != (0.0, 0.0):
            height = tuple(u.from_si(float(v), "length") for v in self.apex_height_range)
        if tuple(self.apex_speed_range) != (0.0, 0.0):
            speed = tuple(u.from_si(float(v), "speed") for v in self.apex_speed_range)
        return RequestLimits(height, speed)

    def options(self, base: ModelParams = ModelParams()) -> dict:
        """The core options (options.OPTIONS, nondimensional) that describe
        this robot: what a node gives config_from besides its other settings."""
        m, limits = self.model(base), self.request_limits()
        return {
            "stiffness": m.stiffness,
            "damping": m.damping,
            "accel_limit": m.accel_max,
            "setpoint_min": m.r0_min,
            "setpoint_max": m.r0_max,
            "rate_limit": m.rate_max,
            "apex_height_range": tuple(limits.height),
            "apex_speed_range": tuple(limits.speed),
        }

    @classmethod
    def of(cls, units: Units, model: ModelParams, limits: RequestLimits = RequestLimits()):
        """Every value in SI of a nondimensional model in units (none left 0)."""
        return cls(
            units.leg_length,
            units.mass,
            units.gravity,
            units.stiffness_si(model.stiffness),
            units.damping_si(model.damping),
            (units.to_si(model.r0_min, "length"), units.to_si(model.r0_max, "length")),
            units.to_si(model.rate_max, "speed"),
            units.to_si(model.accel_max, "accel"),
            tuple(units.to_si(v, "length") for v in limits.height),
            tuple(units.to_si(v, "speed") for v in limits.speed),
        )

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


def _pair(name: str, value) -> tuple:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"robot {name} must be [low, high], got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"robot {name} must be finite, got {[lo, hi]}")
    return lo, hi
