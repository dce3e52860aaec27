"""Apex states: the robot's start and goal apexes, with the leg state."""

from __future__ import annotations

import math

from aslip_planner_interfaces.msg import (
    ApexState,
)

from ...core.model import Units
from .stamps import (
    MessageError,
    ns_to_stamp,
)


def apex_from_msg(msg: ApexState, units: Units, vz_tolerance: float) -> tuple:
    """(height, speed) nondimensional from an ApexState; MessageError if not an apex."""
    z, vx, vz = msg.height, msg.speed, msg.vertical_speed
    if not all(math.isfinite(v) for v in (z, vx, vz)):
        raise MessageError(f"non-finite value (height={z}, speed={vx}, vertical_speed={vz})")
    if abs(vz) > vz_tolerance:
        raise MessageError(f"not an apex: vertical speed {vz:g} m/s (tolerance {vz_tolerance:g})")
    return units.from_si(z, "length"), units.from_si(vx, "speed")


def leg_from_msg(msg: ApexState, units: Units):
    """(r0, r0') nondimensional of an ApexState, or None when it carries none
    (both fields NaN: the planner then chooses the leg state); MessageError
    for half a leg state (one NaN): a set point without its rate is not the
    leg's state, and planning as if none were given would drop it unsaid."""
    r0, dr0 = msg.leg_setpoint, msg.leg_setpoint_rate
    if math.isnan(r0) and math.isnan(dr0):
        return None
    if math.isnan(r0) or math.isnan(dr0):
        raise MessageError(
            f"half a leg state (leg_setpoint={r0}, leg_setpoint_rate={dr0}): give both, "
            "or NaN in both for none"
        )
    return units.from_si(r0, "length"), units.from_si(dr0, "speed")


def apex_msg(height, speed, units: Units, stamp_ns: int, frame="map", leg=None) -> ApexState:
    """An ApexState from a nondimensional apex; leg = (r0, r0') nondimensional or None."""
    msg = ApexState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame
    msg.height = float(units.to_si(height, "length"))
    msg.speed = float(units.to_si(speed, "speed"))
    r0, dr0 = leg if leg is not None else (math.nan, math.nan)
    msg.leg_setpoint = float(units.to_si(r0, "length"))
    msg.leg_setpoint_rate = float(units.to_si(dr0, "speed"))
    return msg
