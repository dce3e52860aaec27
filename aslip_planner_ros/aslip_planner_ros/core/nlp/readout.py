"""Reading a Plan out of a converged NLP solution."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.interpolate import PPoly

from .. import gait
from ..plan import CaseTrajectory, Plan, SetpointProfile
from ..setpoint import braking_tail, held_from, rest_then_join, steered_to
from .problem import PHASES
from .spec import NlpConfig

if TYPE_CHECKING:
    from .ipopt import RawSolution

# How long the published set point shows the held leg state after its tail [sqrt(l0/g)].
TAIL_HOLD = 0.25
# Apex hold (PlannerConfig.apex_leg_hold): the set point brakes to rest no
# earlier than this after the last case's lift-off and is at rest this long
# before the first case's apex [sqrt(l0/g)], so ground offsets a little beyond
# the cases' (which lift off later or reach the apex earlier) still see it.
APEX_HOLD_MARGIN = 0.05
APEX_HOLD_TRIES = 60  # brake start times tried, from the window's end back to its start
# Accelerations tried for the move to the one held set point
# (PlannerConfig.apex_hold_length), gentlest first [fraction of the limit].
APEX_STEER_ACCEL = (0.25, 0.5, 0.75, 1.0)


def extract_plan(config: NlpConfig, raw: RawSolution, start, goal) -> Plan:
    problem, x = raw.problem, raw.x
    cases = [problem.read_case(x, c) for c in range(problem.n_cases)]
    specs = config.cases
    trajectories = [_trajectory(config.model, spec, case) for spec, case in zip(specs, cases)]
    method = problem.config.plan_method
    setpoint, touchdown = method.read_input(config, raw, cases, trajectories, start)
    if config.apex_leg_hold:
        setpoint = apex_hold(config, setpoint, trajectories)
    if config.start_hold > 0:
        setpoint = start_hold(config, setpoint, trajectories)
    policy = method.read_policy(config, raw)
    return Plan(
        method=problem.config.method,
        start=tuple(start),
        goal=tuple(goal),
        setpoint=setpoint,
        touchdown=touchdown,
        cases=trajectories,
        solver=raw.stats,
        config=config.to_dict(),
        gait=gait_record(config, cases),
        policy=policy,
    )


def gait_record(config: NlpConfig, cases: list) -> dict:
    """gait.METRICS at the stance nodes of every case, and their worst."""
    per_case = [
        gait.stance_figures(config.model, *_stance_arrays(spec, c["stance"]))
        for spec, c in zip(config.cases, cases)
    ]
    return {"worst": gait.worst(per_case), "cases": per_case}


def nominal_accel(case: dict):
    """(times, accel) samples of a case over its whole step."""
    times, values = [], []
    t0 = 0.0
    for name in PHASES:
        ph = case[name]
        n = ph["accel"].shape[1]
        times.extend(t0 + np.linspace(0.0, ph["duration"], n))
        values.extend(ph["accel"][0])
        t0 += ph["duration"]
    times, values = np.asarray(times), np.asarray(values)
    keep = np.concatenate([[True], np.diff(times) > 1e-12])
    return times[keep], values[keep]


def published_profile(config: NlpConfig, acc, r0_start, dr0_start) -> SetpointProfile:
    """The published profile: the plan's acceleration, then its braking tail."""
    decel = config.tail_brake * config.model.accel_max
    plan_end = float(acc.x[-1])
    acc = braking_tail(acc, r0_start, dr0_start, decel, TAIL_HOLD)
    return SetpointProfile(
        breaks=[float(v) for v in acc.x],
        accel_coeffs=np.asarray(acc.c).tolist(),
        r0_start=float(r0_start),
        dr0_start=float(dr0_start),
        plan_end=plan_end,
    )


def apex_hold(config: NlpConfig, sp: SetpointProfile, trajectories) -> SetpointProfile:
    """The profile with its leg brought to rest between the last case's
    lift-off and the first case's apex, so the leg state at the next apex,
    (held r0, 0), is known when the plan is made, whichever case the ground
    turns out to be (a step can then be prepared a step ahead). The body
    motion of every case is unchanged: in ascending flight the set point
    moves only the massless leg. The brake (at the tail's deceleration)
    starts as late as lets it end before the window does, so the leg is held
    close to where the plan itself has it at the apex (braking at lift-off
    held the legs of soft-ground plans fully extended, a poor start for the
    next step). With config.apex_hold_length (r*, the default) the set point
    is moved to rest at r* instead, the same for every plan: a step solved
    from an apex then answers that apex after any plan (a kept step, the step
    that holds a goal reached). Where that move does not fit the window, the
    brake above; the profile stays as it was (braking tail after plan_end)
    where no brake fits in that window or keeps the set point in its range."""
    t_from = max(tr.t_liftoff for tr in trajectories) + APEX_HOLD_MARGIN
    t_rest = min(tr.duration for tr in trajectories) - APEX_HOLD_MARGIN
    if sp.plan_end is None or t_from >= min(sp.plan_end, t_rest):
        return sp
    acc = PPoly(np.asarray(sp.accel_coeffs, float), np.asarray(sp.breaks, float))
    if config.apex_hold_length > 0:
        steered = _steer_to_hold(config, sp, acc, t_from, t_rest)
        if steered is not None:
            return steered
    decel = config.tail_brake * config.model.accel_max
    m = config.model
    for t_brake in np.linspace(t_rest, t_from, APEX_HOLD_TRIES):
        held, r_held = held_from(acc, sp.r0_start, sp.dr0_start, float(t_brake), decel)
        if held.x[-2] <= t_rest and m.r0_min <= r_held <= m.r0_max:
            break
    else:
        return sp
    return _held_profile(sp, held, float(t_brake))


def _held_profile(sp: SetpointProfile, accel: PPoly, t_hold: float) -> SetpointProfile:
    """sp with the acceleration accel, whose hold begins at t_hold (the plan's end)."""
    return SetpointProfile(
        breaks=[float(v) for v in accel.x],
        accel_coeffs=np.asarray(accel.c).tolist(),
        r0_start=sp.r0_start,
        dr0_start=sp.dr0_start,
        plan_end=t_hold,
        hold_from=t_hold,
    )


def _steer_to_hold(config, sp, acc, t_from, t_rest) -> SetpointProfile | None:
    """The profile moved, from t_from on, to rest at config.apex_hold_length
    by t_rest, at the gentlest acceleration of APEX_STEER_ACCEL that fits
    and keeps the set point in its range; None where none does."""
    m = config.model
    for share in APEX_STEER_ACCEL:
        move = steered_to(
            acc, sp.r0_start, sp.dr0_start, t_from, config.apex_hold_length, share * m.accel_max
        )
        steered, t_at_rest, lowest, highest = move
        if t_at_rest <= t_rest and m.r0_min <= lowest and highest <= m.r0_max:
            return _held_profile(sp, steered, float(t_from))
    return None


# The start hold joins the plan's own profile at a break at least this far
# before the first case's touchdown [sqrt(l0/g)] (ground a little higher than
# the cases' touches down earlier) and this far after the rest ends.
START_HOLD_MARGIN = 0.05
# Fractions of config.start_hold tried, longest first, where the full rest does not fit.
START_HOLD_TRIES = (1.0, 2.0 / 3.0, 1.0 / 3.0)


def start_hold(config: NlpConfig, sp: SetpointProfile, trajectories) -> SetpointProfile:
    """The profile with the leg at rest, at the state it starts from, for
    config.start_hold after the apex, then joining the plan's own profile
    before the first case's touchdown. A plan that reaches the actuator
    within that time takes over from the held leg without a jump (the
    actuator holds its leg at the apex: apex_hold). Every case is unchanged:
    in descending flight the set point moves only the massless leg, and from
    the join on (before any touchdown) it is the plan's. Kept as it was when
    the plan starts with the leg moving (a free start leg), when no break
    fits, or where the join would leave the set point's range or its
    acceleration limit."""
    if abs(sp.dr0_start) > 1e-12:
        return sp
    t_td = min(tr.t_touchdown for tr in trajectories) - START_HOLD_MARGIN
    breaks = np.asarray(sp.breaks, float)
    acc = PPoly(np.asarray(sp.accel_coeffs, float), breaks)
    m = config.model
    # The longest rest that fits, joining at the latest break that works.
    for t_rest in config.start_hold * np.array(START_HOLD_TRIES):
        joins = breaks[(breaks >= t_rest + START_HOLD_MARGIN) & (breaks <= t_td)]
        for t_join in joins[::-1]:
            joined = rest_then_join(acc, sp.r0_start, t_rest, float(t_join))
            probe = SetpointProfile(list(joined.x), joined.c.tolist(), sp.r0_start, 0.0)
            # (Up to just before t_join too: the join's own acceleration ends
            # there, and a piecewise polynomial at a break is the next piece's.)
            times = np.append(np.linspace(0.0, float(t_join), 200), float(t_join) - 1e-9)
            r, _, a = probe.evaluate(times)
            if r.min() >= m.r0_min and r.max() <= m.r0_max and np.abs(a).max() <= m.accel_max:
                break
        else:
            continue
        break
    else:
        return sp
    return SetpointProfile(
        breaks=[float(v) for v in joined.x],
        accel_coeffs=np.asarray(joined.c).tolist(),
        r0_start=sp.r0_start,
        dr0_start=0.0,
        plan_end=sp.plan_end,
        hold_from=sp.hold_from,
    )


def _stance_arrays(spec, stance: dict) -> tuple:
    """(body, set point, ground, deflection): gait.stance_force's arguments."""
    return stance["body"], stance["setpoint"], spec.ground, stance["deflection"]


def _trajectory(p, spec, case) -> CaseTrajectory:
    keys = ("time", "phase", "x", "y", "vx", "vy", "r0", "dr0", "accel", "force", "deflection")
    cols = {k: [] for k in keys}
    t0 = 0.0
    foot_x = 0.0
    for i, name in enumerate(PHASES):
        ph = case[name]
        body, sp, acc = ph["body"], ph["setpoint"], ph["accel"]
        n = body.shape[1]
        t = t0 + np.linspace(0.0, ph["duration"], n)
        if name == "stance":
            foot_x = cols["x"][-1] - body[0, 0]
        xs = body[0] + (foot_x if name != "descent" else 0.0)
        force = np.zeros(n)
        if name == "stance":
            force = gait.stance_force(p, *_stance_arrays(spec, ph))[0]
        for key, val in zip(
            ("time", "x", "y", "vx", "vy", "r0", "dr0", "accel", "force", "deflection"),
            (t, xs, body[1], body[2], body[3], sp[0], sp[1], acc[0], force, ph["deflection"][0]),
        ):
            cols[key].extend(float(v) for v in val)
        cols["phase"].extend([i] * n)
        t0 += ph["duration"]
    d, s = case["descent"]["duration"], case["stance"]["duration"]
    return CaseTrajectory(
        offset=float(spec.offset),
        spec=spec.to_dict(),
        theta=case["theta"],
        t_touchdown=d,
        t_liftoff=d + s,
        duration=t0,
        **cols,
    )
