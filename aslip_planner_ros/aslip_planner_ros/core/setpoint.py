"""The leg set-point profile as a function of absolute time since the apex.

A plan's input is the set-point acceleration r0''(t), a piecewise polynomial
(scipy PPoly). The set point itself is its exact double integral from the
starting leg state, so the simulation replays precisely what the optimiser saw.

For the robust problem the acceleration is interpolated from shared control
points at fixed times. To evaluate it at a node time that is itself a decision
variable, the interpolant is written in truncated-power form,

    p(t) = sum_d a_d t^d / d!  +  sum_j J_j max(t - T_j, 0)^q / q!,

which is valid on the whole axis (no segment search) and integrates in closed
form: each power rises by one per integration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline, PPoly

LINKING_METHODS = ("linear", "cubic")


def interpolant(knots: np.ndarray, values: np.ndarray, method: str) -> PPoly:
    """Acceleration through the control points: linear (paper) or natural cubic (C2)."""
    knots = np.asarray(knots, float)
    values = np.asarray(values, float)
    if method == "linear":
        slopes = np.diff(values) / np.diff(knots)
        coeffs = np.vstack([slopes, values[:-1]])
        return PPoly(coeffs, knots)
    if method == "cubic":
        return CubicSpline(knots, values, bc_type="natural")
    raise ValueError(f"unknown linking method {method!r}; use one of {LINKING_METHODS}")


def integrate_setpoint(accel: PPoly, r0_start: float, dr0_start: float):
    """Set-point position and velocity PPolys from the acceleration."""
    vel = accel.antiderivative(1)
    pos = accel.antiderivative(2)
    x0 = accel.x[0]
    # Antiderivatives start from zero at x[0]; add the initial leg state.
    vel.c[-1, :] += dr0_start
    pos.c[-1, :] += r0_start + dr0_start * (pos.x[:-1] - x0)
    pos.c[-2, :] += dr0_start
    return pos, vel


@dataclass
class TruncatedPowerBasis:
    """Linear map from control values U to truncated-power coefficients.

    terms: list of (knot, power); coeff[f] is the row vector such that the
    coefficient of term f is coeff[f] @ U.
    """

    terms: list
    coeff: np.ndarray

    @classmethod
    def build(cls, knots: np.ndarray, method: str) -> TruncatedPowerBasis:
        knots = np.asarray(knots, float)
        if abs(knots[0]) > 1e-12:
            raise ValueError("control points must start at t = 0 (the apex)")
        m = len(knots)
        order = 1 if method == "linear" else 3
        terms, rows = [], []
        basis = [interpolant(knots, np.eye(m)[i], method) for i in range(m)]
        for d in range(order + 1):
            terms.append((0.0, d))
            rows.append([b.derivative(d)(0.0) if d else b(0.0) for b in basis])
        for j in range(1, m - 1):
            # Jump of the highest derivative at interior knot j.
            jump = [_highest_derivative_jump(b, j, order) for b in basis]
            terms.append((float(knots[j]), order))
            rows.append(jump)
        return cls(terms, np.asarray(rows, float))

    def evaluate(self, weights, t, integrations: int = 0, fmax=None):
        """Value at time t of the profile with term weights (coeff @ U).

        integrations=0 gives r0'', 1 gives r0' and 2 gives r0 (both without the
        initial leg state). fmax is the max() to use (casadi.fmax for symbols).
        """
        fmax = fmax or np.maximum
        total = 0
        for (knot, power), w in zip(self.terms, weights):
            p = power + integrations
            base = t if knot == 0.0 else fmax(t - knot, 0)
            total = total + w * base**p / math.factorial(p)
        return total


def _highest_derivative_jump(b: PPoly, j: int, order: int) -> float:
    # Local power coefficients: c[0] multiplies (t - x_j)^order.
    return math.factorial(order) * (b.c[0, j] - b.c[0, j - 1])


def node_interval_setpoint(r0, dr0, u0, u1, h, tau):
    """Set point at tau in [0, h] for an acceleration linear from u0 to u1."""
    du = (u1 - u0) / h
    vel = dr0 + u0 * tau + du * tau**2 / 2
    pos = r0 + dr0 * tau + u0 * tau**2 / 2 + du * tau**3 / 6
    return pos, vel


def piecewise_linear_accel(times: np.ndarray, values: np.ndarray) -> PPoly:
    """Acceleration linear between node samples (minimum-effort plan)."""
    times = np.asarray(times, float)
    values = np.asarray(values, float)
    keep = np.concatenate([[True], np.diff(times) > 1e-12])
    return interpolant(times[keep], values[keep], "linear")


MIN_BRAKE_TIME = 1e-6  # [sqrt(l0/g)]


def braking_tail(accel: PPoly, r0_start: float, dr0_start: float, decel: float, hold: float):
    """The acceleration with a tail after its last break: the set point brakes
    to rest at constant deceleration decel, then holds for hold (and after the
    new last break, r0' = 0: it stays there).

    A plan says nothing about the leg after its own end; a tail of this kind
    keeps the set point continuous in r0 and r0' and its acceleration within
    decel, where holding the last velocity (the older rule) could drive it out
    of its range. The planner constrains where it comes to rest
    (problem._stop_in_range)."""
    _, vel = integrate_setpoint(accel, r0_start, dr0_start)
    t_end = float(accel.x[-1])
    v_end = float(vel(t_end))
    order = accel.c.shape[0]
    breaks, pieces = [], []
    if v_end != 0.0:
        # A nearly resting leg brakes more gently over MIN_BRAKE_TIME, so that no
        # two breaks (and no two samples of a message) fall on the same instant.
        t_stop = max(abs(v_end) / decel, MIN_BRAKE_TIME)
        breaks.append(t_end + t_stop)
        pieces.append(-v_end / t_stop)
    breaks.append((breaks[-1] if breaks else t_end) + hold)
    pieces.append(0.0)
    tail = np.zeros((order, len(pieces)))
    tail[-1] = pieces
    return PPoly(np.hstack([accel.c, tail]), np.concatenate([accel.x, breaks]))


def held_from(accel: PPoly, r0_start: float, dr0_start: float, t_from: float, decel: float):
    """(acceleration, held r0): accel up to t_from, then braking to rest at
    constant deceleration decel, then zero (the set point holds still for good).

    Used for the apex hold (readout.apex_hold): in the ascending flight the
    leg is massless and the body ballistic, so once every case has lifted off
    the set point moves nothing; bringing it to rest there makes the leg state
    at the next apex the same whenever that apex comes."""
    pos, vel = integrate_setpoint(accel, r0_start, dr0_start)
    r, v = float(pos(t_from)), float(vel(t_from))
    t_stop = max(abs(v) / decel, MIN_BRAKE_TIME)
    r_held = r + v * t_stop / 2.0
    keep = accel.x < t_from - 1e-12
    breaks = np.concatenate([accel.x[keep], [t_from, t_from + t_stop, t_from + t_stop + 1.0]])
    order = accel.c.shape[0]
    tail = np.zeros((order, 2))
    tail[-1] = [-v / t_stop, 0.0]
    coeffs = np.hstack([accel.c[:, keep[:-1]], tail])
    return PPoly(coeffs, breaks), r_held


def steered_to(accel: PPoly, r0_start: float, dr0_start: float, t_from: float, target, amax):
    """(acceleration, time of rest, lowest and highest set point on the way):
    accel up to t_from, then the shortest move to rest at target with
    |r0''| <= amax (full acceleration one way, then the other: one switch),
    then zero (the set point holds target for good).

    Used for the apex hold at one set point for every plan
    (readout.apex_hold, PlannerConfig.apex_hold_length): every plan then ends
    with the same leg state at its apex, so a step solved from one apex
    answers that apex whichever plan came before."""
    pos, vel = integrate_setpoint(accel, r0_start, dr0_start)
    r, v = float(pos(t_from)), float(vel(t_from))
    stop = v * abs(v) / (2.0 * amax)  # where braking at once would come to rest
    sign = 1.0 if target - r > stop else -1.0
    peak = math.sqrt(max(0.5 * v * v + sign * amax * (target - r), 0.0))
    t_first = max((peak - sign * v) / amax, 0.0)
    t_second = max(peak / amax, MIN_BRAKE_TIME)
    # Set off away from the target first (the leg moving the other way): it
    # turns where braking at once would stop it.
    ends = [r, float(target)] + ([r + stop] if sign * v < 0.0 else [])
    t_switch = t_from + max(t_first, MIN_BRAKE_TIME)
    t_rest = t_switch + t_second
    keep = accel.x < t_from - 1e-12
    breaks = np.concatenate([accel.x[keep], [t_from, t_switch, t_rest, t_rest + 1.0]])
    order = accel.c.shape[0]
    tail = np.zeros((order, 3))
    # (On the braking curve already: the first piece is a pause of MIN_BRAKE_TIME.)
    tail[-1] = [sign * amax if t_first >= MIN_BRAKE_TIME else 0.0, -sign * amax, 0.0]
    coeffs = np.hstack([accel.c[:, keep[:-1]], tail])
    return PPoly(coeffs, breaks), t_rest, min(ends), max(ends)


def rest_then_join(accel: PPoly, r0_start: float, t_rest: float, t_join: float):
    """Acceleration of a set point that rests at r0_start (r0' = 0) until
    t_rest, then moves on the cubic (acceleration linear in time) that meets
    the original profile's r0 and r0' at t_join, an interior break of accel,
    and follows it from there. (The start hold, readout.start_hold.)"""
    pos, vel = integrate_setpoint(accel, r0_start, 0.0)
    r_j, v_j = float(pos(t_join)), float(vel(t_join))
    T = t_join - t_rest
    slope = -12.0 * (r_j - r0_start - v_j * T / 2.0) / T**3
    a0 = (v_j - slope * T * T / 2.0) / T
    j = int(np.searchsorted(accel.x, t_join))  # accel.x[j] == t_join
    order = accel.c.shape[0]
    head = np.zeros((order, 2))
    head[-1, 1] = a0
    if order >= 2:
        head[-2, 1] = slope
    else:
        raise ValueError("a piecewise-constant acceleration cannot join")
    coeffs = np.hstack([head, accel.c[:, j:]])
    breaks = np.concatenate([[0.0, t_rest], accel.x[j:]])
    return PPoly(coeffs, breaks)
