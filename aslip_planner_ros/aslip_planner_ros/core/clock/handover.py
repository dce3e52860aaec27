"""What the actuator follows when plans arrive on the robot's clock (no ROS).

A plan is a function of time since its own apex. When the next apex comes
and no new plan has arrived, the actuator goes on with the plan it has: its
set point and touchdown schedule continued past that apex (with the apex hold
the set point rests there). A plan that arrives later takes over from its
arrival, and the touchdown uses the angle of the plan in force at touchdown.
Where the running set point has left the new plan's by then, the two are
joined (plan_join): the difference is taken out by a cubic over the shortest
time that keeps |r0''| within the actuator's limit, ended before the new
plan's earliest touchdown, so that every case's stance is the plan's (in
flight the model's leg is massless: the join moves no body). HandedOver is a
plan that core.simulate runs as any other (it reads setpoint.evaluate and
touchdown.angle only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..plan import Plan

# Join durations tried (plan_join), as fractions of the time to the new plan's
# earliest touchdown: the first within the limit is taken.
JOIN_FRACTIONS = np.linspace(1.0 / 32.0, 1.0, 32)
JOIN_SAMPLES = 65  # acceleration samples over a join (besides the profile's breaks)


@dataclass(frozen=True)
class Join:
    """How a plan arriving at t_switch [sqrt(l0/g)] takes over: the set point
    is the new plan's plus a correction e(tau), tau = t - t_switch, the cubic
    from (dr, dv) (the set point and rate followed until then minus the new
    plan's) to (0, 0) at tau = duration (0: switched at once, the set point
    jumps by -dr). peak_accel: the largest |r0''| of the joined set point over
    the join [g]; within_limit: whether that is within the actuator's limit."""

    t_switch: float
    duration: float
    dr: float
    dv: float
    peak_accel: float
    within_limit: bool

    @classmethod
    def at_once(cls, t_switch: float, dr: float, dv: float) -> Join:
        """A switch at t_switch with no join: the set point jumps by -dr (an
        unbounded acceleration unless there is nothing to take out)."""
        moved = dr != 0.0 or dv != 0.0
        return cls(t_switch, 0.0, dr, dv, math.inf if moved else 0.0, not moved)

    def correction(self, t):
        """(e, e', e'') at times t since the apex (zero outside the join)."""
        t = np.asarray(t, float)
        if self.duration <= 0.0:
            z = np.zeros_like(t)
            return z, z, z
        T = self.duration
        s = np.clip((t - self.t_switch) / T, 0.0, 1.0)
        on = (t >= self.t_switch) & (t < self.t_switch + T)
        # Cubic Hermite basis h00, h10 (value 1, slope 1 at s = 0; 0, 0 at s = 1).
        e = self.dr * (2 * s**3 - 3 * s**2 + 1) + self.dv * T * (s**3 - 2 * s**2 + s)
        de = (self.dr * (6 * s**2 - 6 * s) + self.dv * T * (3 * s**2 - 4 * s + 1)) / T
        dde = (self.dr * (12 * s - 6) + self.dv * T * (6 * s - 4)) / T**2
        return tuple(np.where(on, v, 0.0) for v in (e, de, dde))


def plan_join(previous: Plan, shift: float, new: Plan, t_switch: float, accel_max: float) -> Join:
    """The join of new (arriving at t_switch) to previous (at time shift of its
    own at this apex): the shortest of JOIN_FRACTIONS of the time to new's
    earliest touchdown whose joined set point keeps |r0''| <= accel_max [g],
    else the longest (the smallest peak; within_limit False). At or after
    that touchdown, or with nothing to take out: switched at once."""
    dr, dv = (-d for d in jump(previous, shift, new, t_switch))
    left = float(new.touchdown.times[0]) - t_switch
    if left <= 0.0 or (dr == 0.0 and dv == 0.0):
        return Join.at_once(t_switch, dr, dv)
    best = None
    for T in JOIN_FRACTIONS * left:
        join = Join(t_switch, float(T), dr, dv, 0.0, False)
        peak = _peak_accel(new.setpoint, join)
        if best is None or peak < best.peak_accel:
            best = Join(t_switch, float(T), dr, dv, peak, peak <= accel_max)
        if peak <= accel_max:
            return best
    return best


def _peak_accel(setpoint, join: Join) -> float:
    """Largest |r0''| of setpoint plus join's correction over the join: on
    samples and at the profile's breaks inside it (exact where the profile's
    acceleration is piecewise linear, as the correction's is)."""
    t0, t1 = join.t_switch, join.t_switch + join.duration
    breaks = np.asarray(setpoint.breaks, float)
    t = np.concatenate((np.linspace(t0, t1, JOIN_SAMPLES), breaks[(breaks > t0) & (breaks < t1)]))
    # Each side of the window's end: the correction's acceleration ends there.
    t = np.append(t, np.nextafter(t1, t0))
    return float(np.max(np.abs(setpoint.evaluate(t)[2] + join.correction(t)[2])))


@dataclass
class HandedOverSetpoint:
    before: object  # SetpointProfile of the plan followed until the handover
    shift: float  # its time at this step's apex [sqrt(l0/g)]
    after: object | None  # SetpointProfile taking over at t_switch (None: none)
    t_switch: float = math.inf
    join: Join | None = None  # how after takes over (None: at once)

    def evaluate(self, t):
        t = np.asarray(t, float)
        old = self.before.evaluate(t + self.shift)
        if self.after is None:
            return old
        new = self.after.evaluate(t)
        if self.join is not None:
            new = tuple(n + c for n, c in zip(new, self.join.correction(t)))
        on = t >= self.t_switch
        return tuple(np.where(on, n, o) for n, o in zip(new, old))


@dataclass
class HandedOverSchedule:
    before: object  # TouchdownSchedule
    shift: float
    after: object | None
    t_switch: float = math.inf

    def angle(self, t):
        t = np.asarray(t, float)
        old = self.before.angle(t + self.shift)
        if self.after is None:
            return old
        return np.where(t >= self.t_switch, self.after.angle(t), old)


def handed_over(
    previous: Plan, shift: float, new: Plan | None, t_switch: float, start, goal, join=None
) -> Plan:
    """The step from apex start [l0, sqrt(g l0)] as the actuator runs it:
    previous (at time shift of its own at this apex) until t_switch, new from
    then (new None, or t_switch inf: previous throughout), joined by join (a
    Join; None: switched at once). Errors are measured to goal."""
    after = None if new is None or not math.isfinite(t_switch) else new
    sp = HandedOverSetpoint(
        previous.setpoint, shift, after and after.setpoint, t_switch, after and join
    )
    td = HandedOverSchedule(previous.touchdown, shift, after and after.touchdown, t_switch)
    config = (after or previous).config
    # The stance feedback of the plan taking over (a policy counts from
    # touchdown, which the switch comes before where the robot is on time).
    policy = (after or previous).policy
    return Plan("handed_over", tuple(start), tuple(goal), sp, td, config=config, policy=policy)


def jump(previous: Plan, shift: float, new: Plan, t_switch: float) -> tuple:
    """(set point, rate) of new minus previous's at the handover t_switch."""
    r_old, v_old, _ = previous.setpoint.evaluate(t_switch + shift)
    r_new, v_new, _ = new.setpoint.evaluate(t_switch)
    return float(r_new - r_old), float(v_new - v_old)
