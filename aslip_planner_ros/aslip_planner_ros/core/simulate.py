"""Testing simulation: replay a plan's set point on shifted ground, apex to apex.

Independent of the collocation: scipy's solve_ivp (DOP853) with event
detection for touchdown, lift-off and apex. The set point r0(t), r0'(t) is the
plan's exact piecewise polynomial; the leg angle held at touchdown comes from
the plan's touchdown schedule. The spring deflection rp is integrated in flight
(in closed form: it relaxes as rp' = -(k/b) rp, too stiff to integrate for
small damping) and enters the touchdown guard.

Ground offset: positive = the ground is higher than the plan expected.
Apex height is measured above the ground the step ran on.

Start error: the true start apex is the plan's plus (height, speed) errors
(an apex estimate that is off); the plan runs unchanged, in time since the
apex, and its apex errors are measured to its goal.

Ground: rigid (default), or compliant (model.Ground: a spring-damper in
series with the leg, its massless contact point deflecting by d); stance then
carries d as a fifth state, integrated by Radau (a stiff ground is a stiff
ODE), and the step starts on an undeflected patch.

Policy plans (Plan.policy, policy.FeedbackPolicy): in stance the set point
(r0, r0') is integrated with the body from the policy's acceleration on the
simulated leg's length and rate, from the plan's set point at touchdown; in
ascending flight it goes on with the plan's acceleration (the offset it
gained in stance held, growing at its rate: the body does not feel it).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from . import model as mdl
from .cases import CaseSpec
from .plan import Plan
from .policy import leg_length_rate

RTOL, ATOL = 1e-10, 1e-12
# Flight is polynomial in time: cap the step so no touchdown crossing is skipped.
FLIGHT_MAX_STEP = 0.01
LEG_LIMIT_TOL = 1e-6

REASONS = {
    "ok": "reached the next apex",
    "foot_below_ground": "the foot is already below the ground at the start apex",
    "fell_in_flight": "the body reached the ground before touchdown",
    "no_touchdown": "no touchdown within the time limit",
    "no_ground_force": "the leg could not push at touchdown",
    "fell_in_stance": "the body reached the ground during stance",
    "no_liftoff": "no lift-off within the time limit",
    "liftoff_downward": "lift-off with downward velocity",
    "leg_limit": "the set point left its length limits during stance",
    "no_apex": "no apex reached",
}


@dataclass
class SimResult:
    offset: float
    success: bool
    reason: str
    start_height_error: float = 0.0  # true start apex minus the plan's [l0]
    start_speed_error: float = 0.0  # [sqrt(g l0)]
    apex_height_error: float = math.nan
    apex_speed_error: float = math.nan
    apex_height: float = math.nan
    apex_speed: float = math.nan
    t_touchdown: float = math.nan
    t_liftoff: float = math.nan
    t_apex: float = math.nan
    touchdown_angle: float = math.nan
    foot_x: float = math.nan  # foot contact, forward of the start apex
    # gait.METRICS over the simulated stance (dense, between the plan's nodes too)
    peak_leg_force: float = math.nan
    min_leg_length: float = math.nan
    max_compression: float = math.nan
    peak_setpoint_accel: float = math.nan  # largest |r0''| in stance [g]
    # the actuator's set point (r0 [l0], r0' [sqrt(g l0)]) at the end apex: the
    # plan's, with the offset a policy gave it in stance; where the next step starts
    setpoint_at_apex: tuple | None = None
    # compliant ground: range of the contact point's deflection d [l0] in stance
    max_ground_deflection: float = 0.0
    min_ground_deflection: float = 0.0
    case: dict | None = None  # the disturbance case run (CaseSpec.to_dict), by simulate_case
    trace: dict = field(default_factory=dict, repr=False)

    def record(self) -> dict:
        d = asdict(self)
        d.pop("trace")
        d.pop("setpoint_at_apex")  # the next step's start, not a figure of this one
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in d.items()}


def _event(fn, direction=0, terminal=True):
    fn.direction, fn.terminal = direction, terminal
    return fn


class _Run:
    def __init__(self, plan: Plan, offset: float, params: mdl.ModelParams, t_max: float, ground):
        self.plan, self.offset, self.p, self.t_max = plan, offset, params, t_max
        self.ground = ground
        self.relax = mdl.spring_relaxation_rate(params)
        self.policy = plan.policy
        self.t_td = self.r_td = 0.0  # touchdown time and leg length (the policy's)
        self.lift = None  # (t, r0 offset, r0' offset) at lift-off of a policy run
        self.trace = {k: [] for k in ("t", "x", "y", "vx", "vy", "r0", "force", "phase")}

    def setpoint(self, t):
        r, v, _ = self.plan.setpoint.evaluate(t)
        return float(r), float(v)

    def flight_rhs(self, _t, s):
        return [s[2], s[3], 0.0, -mdl.GRAVITY]

    def deflection(self, t, rp0, t0):
        return rp0 * math.exp(-self.relax * (t - t0))

    def stance_setpoint(self, t, s):
        """(r0, r0', r0'') in stance at time(s) t, state(s) s: the plan's
        set point, or a policy run's own (its last two states)."""
        r0, dr0, acc = self.plan.setpoint.evaluate(t)
        if self.policy is None:
            return r0, dr0, acc
        r0, dr0 = s[-2], s[-1]
        body = s[:-2]
        deriv, _, length = mdl.stance(self.p, self.ground, body, r0, dr0)
        rate = leg_length_rate(body, deriv)
        return r0, dr0, self.policy.accel(acc, t - self.t_td, length, self.r_td, rate)

    def stance_rhs(self, t, s):
        if self.policy is None:
            r0, dr0 = self.setpoint(t)
            return list(mdl.stance(self.p, self.ground, s, r0, dr0)[0])
        r0, dr0, acc = self.stance_setpoint(t, s)
        return [*mdl.stance(self.p, self.ground, s[:-2], r0, dr0)[0], dr0, acc]

    def force(self, t, s):
        return self.leg(t, s)[0]

    def leg(self, t, s):
        """(leg force, leg length) in stance at time(s) t, state(s) s."""
        r0, dr0, _ = self.stance_setpoint(t, s)
        body = s if self.policy is None else s[:-2]
        return mdl.stance(self.p, self.ground, body, r0, dr0)[1:]

    def flight_setpoint(self, t):
        """(r0, r0') in flight: the plan's, with a policy run's offset after
        lift-off."""
        r0, dr0, _ = self.plan.setpoint.evaluate(t)
        if self.lift is not None:
            t_lo, off, off_rate = self.lift
            r0, dr0 = r0 + off + off_rate * (t - t_lo), dr0 + off_rate
        return r0, dr0

    def log(self, sol, phase, foot_x=0.0, stance=False):
        t = sol.t
        if phase == 1:
            r0 = self.stance_setpoint(t, sol.y)[0]
        else:
            r0 = self.flight_setpoint(t)[0]
        y = sol.y
        self.trace["t"].extend(t)
        self.trace["x"].extend(y[0] + foot_x)
        self.trace["y"].extend(y[1] - (0.0 if stance else self.offset))
        self.trace["vx"].extend(y[2])
        self.trace["vy"].extend(y[3])
        self.trace["r0"].extend(r0)
        f = self.leg(t, y)[0] if stance and phase == 1 else 0 * t
        self.trace["force"].extend(f)
        self.trace["phase"].extend([phase] * len(t))


def simulate(
    plan: Plan,
    offset: float = 0.0,
    params: mdl.ModelParams | None = None,
    t_max: float = 6.0,
    ground: mdl.Ground = mdl.Ground(),
    start_error: tuple = (0.0, 0.0),
) -> SimResult:
    """Run one step of the plan on ground shifted by offset [l0] (rigid, or
    compliant), from its start apex off by start_error (height, speed)."""
    if params is None:
        params = mdl.ModelParams(**plan.config.get("model", {}))
    ground.validate()
    run = _Run(plan, float(offset), params, t_max, ground)
    dh, dv = (float(e) for e in start_error)
    if not (math.isfinite(dh) and math.isfinite(dv)):
        raise ValueError(f"start error must be finite, got {start_error!r}")
    res = SimResult(offset=float(offset), success=False, reason="no_apex")
    res.start_height_error, res.start_speed_error = dh, dv
    out = _descend(run, res)
    if out is not None:
        out = _stance(run, res, *out)
    if out is not None:
        _ascend(run, res, *out)
    res.trace = {k: np.asarray(v) for k, v in run.trace.items()}
    return res


def _fail(res: SimResult, reason: str):
    res.success, res.reason = False, reason
    return None


def _descend(run: _Run, res: SimResult):
    h0 = run.plan.start[0] + res.start_height_error
    v0 = run.plan.start[1] + res.start_speed_error
    td = run.plan.touchdown

    rp0 = 0.0  # the spring has relaxed at the apex (docs/design.md)

    def guard(t, s):
        return mdl.touchdown_guard(
            s[1] - run.offset,
            run.setpoint(t)[0],
            run.deflection(t, rp0, 0.0),
            math.cos(float(td.angle(t))),
        )

    def ground(_t, s):
        return s[1] - run.offset

    s0 = [0.0, h0, v0, 0.0]
    if guard(0.0, s0) <= 0:
        return _fail(res, "foot_below_ground")
    sol = solve_ivp(
        run.flight_rhs,
        (0.0, run.t_max),
        s0,
        method="DOP853",
        rtol=RTOL,
        atol=ATOL,
        max_step=FLIGHT_MAX_STEP,
        events=(_event(guard, -1), _event(ground, -1)),
    )
    run.log(sol, 0)
    if sol.t_events[1].size:
        return _fail(res, "fell_in_flight")
    if not sol.t_events[0].size:
        return _fail(res, "no_touchdown")
    t_td, s_td = sol.t_events[0][0], sol.y_events[0][0]
    theta = float(td.angle(t_td))
    length = run.setpoint(t_td)[0] + run.deflection(t_td, rp0, 0.0)
    foot_x = s_td[0] + length * math.sin(theta)
    res.t_touchdown, res.touchdown_angle, res.foot_x = float(t_td), theta, float(foot_x)
    stance0 = [s_td[0] - foot_x, s_td[1] - run.offset, s_td[2], s_td[3]]
    return t_td, stance0, foot_x


def _stance(run: _Run, res: SimResult, t_td, s0, foot_x):
    p = run.p
    # The leg must push at touchdown (checked on the leg alone: on an
    # undamped compliant ground the force starts at exactly 0 and builds up
    # as the ground deflects).
    r0, dr0 = run.setpoint(t_td)
    if mdl.leg_force(p, *s0, r0, dr0) < 0:
        return _fail(res, "no_ground_force")
    if not run.ground.rigid:
        s0 = [*s0, 0.0]  # an undeflected patch
    if run.policy is not None:
        run.t_td, run.r_td = t_td, mdl.leg_length(s0[0], s0[1])
        s0 = [*s0, r0, dr0]

    def liftoff(t, s):
        return run.force(t, s)

    def ground(_t, s):
        return s[1]

    sol = solve_ivp(
        run.stance_rhs,
        (t_td, t_td + run.t_max),
        s0,
        method="DOP853" if run.ground.rigid else "Radau",
        rtol=RTOL,
        atol=ATOL,
        events=(_event(liftoff, -1), _event(ground, -1)),
        dense_output=True,
    )
    run.log(sol, 1, foot_x, stance=True)
    if sol.t_events[1].size:
        return _fail(res, "fell_in_stance")
    if not sol.t_events[0].size:
        return _fail(res, "no_liftoff")
    t_lo, s_lo = sol.t_events[0][0], sol.y_events[0][0]
    ts = np.append(sol.t, t_lo)
    r0 = run.stance_setpoint(ts, np.column_stack([sol.y, s_lo]))[0]
    if np.any(r0 < p.r0_min - LEG_LIMIT_TOL) or np.any(r0 > p.r0_max + LEG_LIMIT_TOL):
        return _fail(res, "leg_limit")
    if run.policy is not None:
        ff, ff_rate, _ = run.plan.setpoint.evaluate(t_lo)
        run.lift = (float(t_lo), float(s_lo[-2] - ff), float(s_lo[-1] - ff_rate))
    res.t_liftoff = float(t_lo)
    _stance_figures(run, res, sol, t_td, t_lo)
    if s_lo[3] <= 0:
        return _fail(res, "liftoff_downward")
    return t_lo, list(s_lo[:4]), foot_x


STANCE_SAMPLES = 400  # dense samples of the stance for its gait figures


def _stance_figures(run: _Run, res: SimResult, sol, t_td: float, t_lo: float) -> None:
    t = np.linspace(t_td, t_lo, STANCE_SAMPLES)
    states = sol.sol(t)
    force, length = run.leg(t, states)
    r0, _, acc = run.stance_setpoint(t, states)
    res.peak_setpoint_accel = float(np.max(np.abs(acc)))
    res.peak_leg_force = float(np.max(force))
    res.min_leg_length = float(np.min(length))
    res.max_compression = float(np.max(r0 - length))
    if not run.ground.rigid:
        res.max_ground_deflection = float(np.max(states[4]))
        res.min_ground_deflection = float(np.min(states[4]))


def _ascend(run: _Run, res: SimResult, t_lo, s0, foot_x):
    def apex(_t, s):
        return s[3]

    sol = solve_ivp(
        run.flight_rhs,
        (t_lo, t_lo + run.t_max),
        s0,
        method="DOP853",
        rtol=RTOL,
        atol=ATOL,
        max_step=FLIGHT_MAX_STEP,
        events=(_event(apex, -1),),
    )
    run.log(sol, 2, foot_x, stance=True)
    if not sol.t_events[0].size:
        return _fail(res, "no_apex")
    s = sol.y_events[0][0]
    h1, v1 = run.plan.goal
    res.success, res.reason = True, "ok"
    res.t_apex = float(sol.t_events[0][0])
    res.apex_height, res.apex_speed = float(s[1]), float(s[2])
    res.apex_height_error = res.apex_height - h1
    res.apex_speed_error = res.apex_speed - v1
    res.setpoint_at_apex = tuple(float(v) for v in run.flight_setpoint(res.t_apex))
    return s


def simulate_case(plan: Plan, spec: CaseSpec, params=None, t_max: float = 6.0) -> SimResult:
    """Run one step of the plan in the world of a disturbance case: the one
    place a case enters the simulation, through the same hooks of its kinds
    (disturbances/) the NLP reads: its ground's height and impedance, and its
    true start apex (CaseSpec.start, in its own frame; here in the estimate's,
    above the expected ground)."""
    offset = spec.ground_height
    h, v = spec.start(plan.start)
    start_error = (h + offset - plan.start[0], v - plan.start[1])
    res = simulate(plan, offset, params, t_max, spec.ground, start_error)
    res.case = spec.to_dict()
    return res


def default_offsets(n: int = 11, limit: float = 0.1) -> list:
    return [float(v) for v in np.round(np.linspace(-limit, limit, n), 12)]


def simulate_many(plan: Plan, offsets=None) -> list:
    return [simulate(plan, d) for d in (default_offsets() if offsets is None else offsets)]


def apex_error(res: SimResult) -> float:
    """The larger of a run's apex height and speed errors (to the plan's
    goal), inf where it fell."""
    if not res.success:
        return math.inf
    return max(abs(res.apex_height_error), abs(res.apex_speed_error))


def largest_apex_error(plan: Plan, offsets=None) -> float:
    """The largest apex error (apex_error) of plan simulated at offsets
    (default_offsets where None); inf where a step falls."""
    return max((apex_error(res) for res in simulate_many(plan, offsets)), default=0.0)
