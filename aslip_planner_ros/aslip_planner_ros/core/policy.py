"""A stance feedback policy: the set point's acceleration in stance is the
plan's feed-forward plus a feedback on what the leg senses.

The law (one line for a robot's controller), in stance, tau the time since
touchdown [sqrt(l0/g)], r the leg length the leg senses [l0], r_td its length
at touchdown, r' its rate [sqrt(g l0)]:

    r0''(t) = a_ff(t) + K(tau) (r - r_td) + D(tau) r'

and r0'' = a_ff(t) in flight; the controller integrates r0'' into its set
point (r0, r0'), which starts each step at the plan's. K [g / l0] and D
[1 / sqrt(l0/g)] are polynomials in tau / span (Bernstein coefficients: the
policy's gains), held at their end values beyond span. With K = D = 0 this
is the open-loop plan exactly.

Why feedback on the acceleration (not on r0 itself): the set point stays
continuous with its rate at touchdown and lift-off whatever the gains, its
acceleration stays one bounded quantity the actuator limit applies to, and on
compliant ground the law is explicit (a feedback on r0 would make r0' depend
on the ground's deflection rate, which depends on r0'). The choice of sensed
quantity is SENSED; a new one is a new entry there and in accel().

Every function is plain arithmetic over NumPy or CasADi alike (the NLP and the
testing simulation share it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SENSED = ("leg_length",)  # (r - r_td, r'): what the gains multiply


def bernstein(coefficients, s, fmin=np.minimum, fmax=np.maximum):
    """The polynomial of these Bernstein (Bezier) coefficients at s, held at
    its end values outside [0, 1]: smooth in s, so the NLP sees no kinks."""
    s = fmin(fmax(s, 0.0), 1.0)
    n = len(coefficients) - 1
    out = 0.0
    for i, c in enumerate(coefficients):
        out = out + c * math.comb(n, i) * s**i * (1.0 - s) ** (n - i)
    return out


def leg_length_rate(state, derivative):
    """r' of the leg (body to foot) from a stance state (x, y, vx, vy[, d])
    and its derivative (the model's stance(); d' on compliant ground)."""
    x, y, vx, vy = state[0], state[1], state[2], state[3]
    if len(derivative) > 4:
        y, vy = y + state[4], vy + derivative[4]
    return (x * vx + y * vy) / (x * x + y * y) ** 0.5


def sensed_in_stance(case) -> tuple:
    """(t, r, r') at a planned case's stance nodes (a plan.CaseTrajectory:
    t from the start apex [sqrt(l0/g)], r the leg length [l0], r' its rate
    [sqrt(g l0)]): what the leg senses there, the foot where the touchdown
    angle puts it. On compliant ground r includes the contact point's
    deflection and r' is differentiated from the samples."""
    phase = np.asarray(case.phase)
    stance = np.flatnonzero(phase == 1)
    if not stance.size:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    t = np.asarray(case.time, float)[stance]
    x, y = np.asarray(case.x, float)[stance], np.asarray(case.y, float)[stance]
    vx, vy = np.asarray(case.vx, float)[stance], np.asarray(case.vy, float)[stance]
    d = np.asarray(case.deflection, float)[stance]
    foot_x = x[0] + case.r0[stance[0]] * math.sin(case.theta)
    length = np.hypot(x - foot_x, y + d)
    if np.any(d) and len(t) > 1:
        rate = np.gradient(length, t)
    else:
        rate = ((x - foot_x) * vx + y * vy) / length
    return t, length, rate


@dataclass
class FeedbackPolicy:
    """The stance feedback of a plan (the law in the module's docstring).

    span [sqrt(l0/g)]: the time since touchdown the gain polynomials span.
    stiffness_gain [g / l0]: K's Bernstein coefficients over [0, span] (one:
        a constant gain); damping_gain [1 / sqrt(l0/g)]: D's.
    sensed: what the gains multiply (SENSED).
    """

    span: float
    stiffness_gain: list
    damping_gain: list
    sensed: str = "leg_length"

    def gains(self, tau, fmin=np.minimum, fmax=np.maximum) -> tuple:
        """(K, D) at time(s) tau since touchdown."""
        s = tau / self.span
        return (
            bernstein(self.stiffness_gain, s, fmin, fmax),
            bernstein(self.damping_gain, s, fmin, fmax),
        )

    def accel(self, feedforward, tau, length, length_td, rate, fmin=np.minimum, fmax=np.maximum):
        """r0'' in stance: the feed-forward plus the feedback."""
        k, d = self.gains(tau, fmin, fmax)
        return feedforward + k * (length - length_td) + d * rate

    @property
    def is_zero(self) -> bool:
        return not any(self.stiffness_gain) and not any(self.damping_gain)

    def check(self) -> None:
        """ValueError for a policy that cannot be applied."""
        if not self.stiffness_gain or len(self.damping_gain) != len(self.stiffness_gain):
            raise ValueError("a feedback policy needs as many damping as stiffness gains, >= 1")
        numbers = [self.span, *self.stiffness_gain, *self.damping_gain]
        if not all(math.isfinite(float(v)) for v in numbers):
            raise ValueError("a feedback policy's span and gains must be finite")
        if not self.span > 0:
            raise ValueError(f"a feedback policy's span must be positive, got {self.span}")
        if self.sensed not in SENSED:
            raise ValueError(f"unknown sensed quantity {self.sensed!r}; use one of {SENSED}")

    def to_dict(self) -> dict:
        return {
            "span": float(self.span),
            "stiffness_gain": [float(v) for v in self.stiffness_gain],
            "damping_gain": [float(v) for v in self.damping_gain],
            "sensed": self.sensed,
        }

    @classmethod
    def from_dict(cls, d: dict) -> FeedbackPolicy:
        policy = cls(
            span=float(d["span"]),
            stiffness_gain=[float(v) for v in d["stiffness_gain"]],
            damping_gain=[float(v) for v in d["damping_gain"]],
            sensed=str(d.get("sensed", "leg_length")),
        )
        policy.check()
        return policy
