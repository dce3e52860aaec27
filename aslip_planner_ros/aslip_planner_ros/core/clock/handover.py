"""What the actuator follows when plans arrive on the robot's clock (no ROS).

A plan is a function of time since its own apex. When the next apex comes
and no new plan has arrived, the actuator goes on with the plan it has: its
set point and touchdown schedule continued past that apex (with the apex hold
the set point rests there). A plan that arrives later takes over from its
arrival: the set point may jump there, and the touchdown uses the angle of the
plan in force at touchdown. HandedOver is a plan that core.simulate runs as
any other (it reads setpoint.evaluate and touchdown.angle only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..plan import Plan


@dataclass
class HandedOverSetpoint:
    before: object  # SetpointProfile of the plan followed until the handover
    shift: float  # its time at this step's apex [sqrt(l0/g)]
    after: object | None  # SetpointProfile taking over at t_switch (None: none)
    t_switch: float = math.inf

    def evaluate(self, t):
        t = np.asarray(t, float)
        old = self.before.evaluate(t + self.shift)
        if self.after is None:
            return old
        new = self.after.evaluate(t)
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
    previous: Plan, shift: float, new: Plan | None, t_switch: float, start, goal
) -> Plan:
    """The step from apex start [l0, sqrt(g l0)] as the actuator runs it:
    previous (at time shift of its own at this apex) until t_switch, new from
    then (new None, or t_switch inf: previous throughout). Errors are measured
    to goal."""
    after = None if new is None or not math.isfinite(t_switch) else new
    sp = HandedOverSetpoint(previous.setpoint, shift, after and after.setpoint, t_switch)
    td = HandedOverSchedule(previous.touchdown, shift, after and after.touchdown, t_switch)
    config = (after or previous).config
    return Plan("handed_over", tuple(start), tuple(goal), sp, td, config=config)


def jump(previous: Plan, shift: float, new: Plan, t_switch: float) -> tuple:
    """(set point, rate) of new minus previous's at the handover t_switch."""
    r_old, v_old, _ = previous.setpoint.evaluate(t_switch + shift)
    r_new, v_new, _ = new.setpoint.evaluate(t_switch)
    return float(r_new - r_old), float(v_new - v_old)
