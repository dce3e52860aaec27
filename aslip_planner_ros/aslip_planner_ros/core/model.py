"""ASLIP model: parameters, hybrid dynamics, guards and unit conversion.

Units: everything in the core is nondimensional, with the maximum set-point
length l0, the body mass m and gravity g as base units (time in sqrt(l0/g),
speed in sqrt(g l0), force in m g).

Frames: x forward, y up. In flight, (x, y) is the body position with the ground
of the current case at y = 0. In stance, (x, y) is the body position relative
to the foot contact point. The leg angle is measured from the downward vertical,
positive when the foot is ahead of the body (x_foot = x + L sin(theta)).

Every function here is plain arithmetic, so it evaluates on floats, NumPy arrays
and CasADi symbols alike; that keeps the collocation and the testing simulation
on one definition of the physics.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

# The leg state (set point [l0], rate [sqrt(g l0)]) an NLP whose start leg is
# free is given (it does not use it), and the set point the seeds start from.
FREE_LEG = (0.95, 0.0)


@dataclass(frozen=True)
class ModelParams:
    """Nondimensional ASLIP parameters (paper, Table I) and actuator limits."""

    stiffness: float = 20.0  # k [m g / l0]
    damping: float = 0.89  # b [m sqrt(g / l0)]
    r0_min: float = 0.5  # shortest set point [l0]
    r0_max: float = 1.0  # longest set point [l0]
    accel_max: float = 5.0  # |r0''| limit [g]
    rate_max: float = 0.0  # |r0'| limit [sqrt(g l0)]; 0 = none (the paper has none)

    def validate(self) -> None:
        checks = {
            "stiffness": self.stiffness > 0,
            "damping": self.damping > 0,
            "r0_min": 0 < self.r0_min < self.r0_max,
            "r0_max": self.r0_max <= 1.0 + 1e-12,
            "accel_max": self.accel_max > 0,
            "rate_max": self.rate_max >= 0,
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not (ok and math.isfinite(value)):
                raise ValueError(f"model parameter {name}={value!r} is out of range")

    def to_dict(self) -> dict:
        return asdict(self)


GRAVITY = 1.0
MASS = 1.0


def leg_length(x, y):
    return (x * x + y * y) ** 0.5


def leg_speed(x, y, vx, vy):
    """Rate of change of the body-to-foot distance."""
    return (x * vx + y * vy) / leg_length(x, y)


def leg_force(p: ModelParams, x, y, vx, vy, r0, dr0):
    """Axial spring-damper force on the body in stance (positive pushes away).

    It is also the lift-off guard: stance ends where this force reaches zero,
    which because of the damping is not where the spring deflection does.
    """
    r = leg_length(x, y)
    return p.stiffness * (r0 - r) + p.damping * (dr0 - leg_speed(x, y, vx, vy))


def stance_accel(p: ModelParams, x, y, vx, vy, r0, dr0):
    """Body acceleration in stance, foot at the origin."""
    f = leg_force(p, x, y, vx, vy, r0, dr0)
    r = leg_length(x, y)
    return x * f / (MASS * r), y * f / (MASS * r) - GRAVITY


def spring_relaxation_rate(p: ModelParams) -> float:
    """rp' = -(k/b) rp in flight: the massless foot carries no force."""
    return p.stiffness / p.damping


@dataclass(frozen=True)
class Ground:
    """The ground under the foot: rigid, or a spring-damper in series with the leg.

    stiffness [m g / l0] and damping [m sqrt(g / l0)], the leg's units; an
    infinite stiffness is rigid ground (the model above, exactly). The
    compliant ground's contact point is massless and moves vertically: its
    deflection d [l0] (positive down) obeys

        F (y + d) / r = stiffness d + damping d'

    (the leg's push on the foot, vertical part, equals the ground's force),
    with r = sqrt(x^2 + (y + d)^2) the leg length and F the leg force, whose
    r' includes the foot's motion. The ground is undeflected at touchdown
    (each step lands on a new patch).
    """

    stiffness: float = math.inf
    damping: float = 0.0

    @property
    def rigid(self) -> bool:
        # A symbolic stiffness (the NLP's case parameter) is compliant ground.
        return isinstance(self.stiffness, (int, float)) and math.isinf(self.stiffness)

    def validate(self) -> None:
        ok = self.stiffness > 0 and self.damping >= 0 and math.isfinite(self.damping)
        if not (ok and not math.isnan(self.stiffness)):
            raise ValueError(
                f"ground stiffness must be positive and damping >= 0, got "
                f"{self.stiffness!r}, {self.damping!r}"
            )


def compliant_stance(p: ModelParams, ground: Ground, x, y, vx, vy, d, r0, dr0):
    """(ax, ay, d', leg force) in stance on compliant ground (Ground), foot
    above the undeflected contact point by -d."""
    yf = y + d
    r = leg_length(x, yf)
    c = yf / r
    f0 = p.stiffness * (r0 - r) + p.damping * (dr0 - (x * vx + yf * vy) / r)
    dd = (f0 * c - ground.stiffness * d) / (ground.damping + p.damping * c * c)
    f = f0 - p.damping * c * dd
    return x * f / (MASS * r), yf * f / (MASS * r) - GRAVITY, dd, f


def stance(p: ModelParams, ground: Ground | None, state, r0, dr0):
    """The stance model, for every caller (the NLP, the gait figures, the
    simulation), on numbers, arrays or CasADi expressions alike: state
    (x, y, vx, vy) on rigid ground (ground None or rigid), (x, y, vx, vy, d)
    on compliant ground, to (the state's derivative as a tuple, leg force,
    leg length)."""
    x, y, vx, vy = state[0], state[1], state[2], state[3]
    if ground is None or ground.rigid:
        ax, ay = stance_accel(p, x, y, vx, vy, r0, dr0)
        return (vx, vy, ax, ay), leg_force(p, x, y, vx, vy, r0, dr0), leg_length(x, y)
    d = state[4]
    ax, ay, dd, force = compliant_stance(p, ground, x, y, vx, vy, d, r0, dr0)
    return (vx, vy, ax, ay, dd), force, leg_length(x, y + d)


def touchdown_guard(y, r0, rp, cos_theta):
    """Zero when the foot, at a leg angle with this cosine, reaches the ground y = 0."""
    return y - (r0 + rp) * cos_theta


@dataclass(frozen=True)
class Units:
    """Conversion between SI and the core's nondimensional units."""

    leg_length: float = 1.0  # l0 [m]
    mass: float = 1.0  # m [kg]
    gravity: float = 9.81  # g [m/s^2]

    def validate(self) -> None:
        for name in ("leg_length", "mass", "gravity"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")

    @property
    def time(self) -> float:
        return math.sqrt(self.leg_length / self.gravity)

    @property
    def speed(self) -> float:
        return math.sqrt(self.gravity * self.leg_length)

    @property
    def force(self) -> float:
        return self.mass * self.gravity

    def stiffness_si(self, k: float) -> float:
        """Nondimensional stiffness to N/m."""
        return k * self.mass * self.gravity / self.leg_length

    def damping_si(self, b: float) -> float:
        """Nondimensional damping to N s/m."""
        return b * self.mass * math.sqrt(self.gravity / self.leg_length)

    # Scale factor from nondimensional to SI for each kind of quantity.
    def scale(self, kind: str) -> float:
        return {
            "length": self.leg_length,
            "time": self.time,
            "speed": self.speed,
            "accel": self.gravity,
            "force": self.force,
            "angle": 1.0,
        }[kind]

    def to_si(self, value, kind: str):
        return value * self.scale(kind)

    def from_si(self, value, kind: str):
        return value / self.scale(kind)
