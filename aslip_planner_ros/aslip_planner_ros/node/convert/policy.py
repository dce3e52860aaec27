"""The stance feedback of a policy plan <-> SetpointPolicy (its law in the
message's comment and in core/policy.py). The gains carry over exactly as
Bernstein coefficients scaled to SI, and sampled besides."""

from __future__ import annotations

import numpy as np
from aslip_planner_interfaces.msg import SetpointPolicy

from ...core.model import Units
from ...core.plan import Plan
from ...core.policy import FeedbackPolicy, sensed_in_stance
from .stamps import MessageError, ns_to_stamp

GAIN_SAMPLES = 51  # K and D sampled over [0, span]


def _gain_scales(units: Units) -> tuple:
    """SI per nondimensional unit of K [g/l0 -> 1/s^2] and D [sqrt(g/l0) -> 1/s]."""
    k = units.scale("accel") / units.scale("length")
    return k, units.scale("accel") / units.scale("speed")


def policy_message(plan: Plan, units: Units, stamp_ns: int) -> SetpointPolicy:
    """The plan's policy in SI; an empty one (no gains) for an open-loop plan."""
    msg = SetpointPolicy()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    policy = plan.policy
    if policy is None:
        return msg
    k_si, d_si = _gain_scales(units)
    msg.sensed = policy.sensed
    msg.span = float(units.to_si(policy.span, "time"))
    msg.stiffness_coefficients = [float(v) * k_si for v in policy.stiffness_gain]
    msg.damping_coefficients = [float(v) * d_si for v in policy.damping_gain]
    tau = np.linspace(0.0, policy.span, GAIN_SAMPLES)
    k, d = policy.gains(tau)
    msg.gain_times = (units.to_si(tau, "time")).tolist()
    msg.stiffness_gain = (np.asarray(k, float) * k_si).tolist()
    msg.damping_gain = (np.asarray(d, float) * d_si).tolist()
    if plan.cases:
        t, r, rate = sensed_in_stance(plan.nominal)
        msg.nominal_times = units.to_si(t, "time").tolist()
        msg.nominal_leg_length = units.to_si(r, "length").tolist()
        msg.nominal_leg_rate = units.to_si(rate, "speed").tolist()
    return msg


def policy_from_message(msg: SetpointPolicy, units: Units) -> FeedbackPolicy | None:
    """The core policy of a SetpointPolicy (from its coefficients), None for
    an empty one. MessageError for one that cannot be applied."""
    k, d = list(msg.stiffness_coefficients), list(msg.damping_coefficients)
    if not msg.sensed and not k and not d:
        return None
    k_si, d_si = _gain_scales(units)
    try:
        policy = FeedbackPolicy(
            span=float(units.from_si(msg.span, "time")),
            stiffness_gain=[v / k_si for v in k],
            damping_gain=[v / d_si for v in d],
            sensed=msg.sensed,
        )
        policy.check()
    except ValueError as exc:
        raise MessageError(f"setpoint policy: {exc}") from None
    return policy
