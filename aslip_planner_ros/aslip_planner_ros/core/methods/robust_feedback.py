"""The robust feedback plan (a policy plan): the robust plan's shared
set-point profile as a feed-forward, plus a stance feedback on what the leg
senses (policy.FeedbackPolicy: r0'' = a_ff + K(tau) (r - r_td) + D(tau) r'),
its gains shared decision variables beside the profile. Every case follows
the policy from its own state, so cases that touch down together (a soft
ground under the nominal touchdown, a start-speed error) get set points of
their own: the open-loop plan cannot end both of their stances at one apex.

The NLP is the robust one (ProfileInput) but for stance: each case's set
point there is the profile (exactly) plus the feedback's offset, a
collocated state of its own (Hermite-Simpson, with the body) driven by the
policy's part of the acceleration at the nodes and midpoints; after lift-off
the offset goes on at the rate it had (the body does not feel it in flight).
Actuator limits hold per case: |r0''| at the stance nodes and midpoints
(ACCEL_MARGIN), r0's range at every node (with the sag margin of the
acceleration limit). Cases that touch down with an earlier one meet the
goal within a band (twin_goal_tolerance), a constraint, so the problem stays
one of constraints alone.

A cold solve is the robust plan of the same cases, then this NLP from it
with zero gains (a feasible point of it but for the twins' band).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import casadi as ca
import numpy as np

from ..model import stance as stance_model
from ..nlp import ipopt
from ..nlp.problem import sag
from ..nlp.readout import extract_plan, published_profile
from ..policy import FeedbackPolicy, leg_length_rate
from ..requests import ErrorCode, failure_code
from ..setpoint import interpolant
from ..simulate import apex_error, simulate_case
from .base import NLP_FIELD, SOLVER_FIELD
from .robust import ProfileInput, Robust, RobustOptions, shared_profile, touchdown_schedule

# The gain polynomials span this time since touchdown [sqrt(l0/g)], longer
# than a stance (0.5-0.8 over the envelope), so no node meets the hold beyond.
GAIN_SPAN = 1.2
# Bounds of the gains: a stiffness gain of 100 g/l0 moves the set point's
# acceleration by the whole limit (5 g) at a compression of 0.05 l0. With
# 40 on the damping gain the soft-ground case at 10x the leg's stiffness
# held it at both ends (error 1.7e-2); with 200 the stiffness gain then
# reached its bound, still over 1e-2 (docs/results.md, "Policy plans").
MAX_STIFFNESS_GAIN = 200.0
MAX_DAMPING_GAIN = 200.0
# |r0''| is held at the stance nodes and midpoints within the limit less a
# margin of ACCEL_MARGIN fb^2 / limit, fb the feedback's part there: the
# closed loop's acceleration between them is not a polynomial the rows bound
# (with no margin the simulated stance reached 5.07 g of 5), while the
# feed-forward's is bounded exactly by its control values. A margin of the
# limit itself made the open-loop plan, which often uses the whole limit,
# infeasible at zero gains; one of |fb| (smoothed at 0) stalled the solves.
ACCEL_MARGIN = 0.2
# How closely a case that touches down with an earlier one meets the goal
# (twin_goal_tolerance) by default [l0, sqrt(g l0)]: half of 1e-2, reached
# with gain_terms 4 on soft ground at twice the leg's stiffness (at ten times
# it the best measured was 1.6e-2: such a case set needs a wider band).
TWIN_GOAL_TOLERANCE = 5e-3
# Where the twins cannot meet the band asked for, it is widened by these
# factors in turn (each a solve of at most BAND_CAP iterations: the solves
# that met a band took 120-250), up to MAX_TWIN_BAND.
BAND_STEPS = (1.0, 4.0, 16.0)
BAND_CAP = 400
MAX_TWIN_BAND = 0.1
# How far a case's simulated apex error may be from its planned one before
# the plan is refused (verify) [l0, sqrt(g l0)]: the simulated height cases
# of accepted plans were within 2e-4.
VERIFY_TOLERANCE = 1e-3
# The NLP's gain variables are the gains over these (about unit size where
# the gains matter: measured solutions had K 10-80, D 1-20).
STIFFNESS_SCALE = 50.0
DAMPING_SCALE = 5.0


@dataclass(frozen=True)
class FeedbackOptions(RobustOptions):
    """The robust method's options and the feedback's own.

    gain_terms: Bernstein coefficients of each gain over [0, gain_span]
        since touchdown (1: constant gains). Measured on soft ground at twice
        the leg's stiffness: constant gains changed its error little (0.18
        -> 0.21 with the slack in the cost), 4 terms met 5e-3.
    gain_span [sqrt(l0/g)]: the time the gain polynomials span.
    gain_regularization: weight of the sum of squared scaled gains (the NLP's
        gain variables) in the cost; 0 (the default) keeps the problem one
        of constraints alone, solved to its first feasible point.
    feedback_hessian: IPOPT's Hessian of the feedback NLP's solve: L-BFGS
        found the twins' band (120-250 iterations) where the exact Hessian,
        with the twins' errors in the cost, stalled at 1e-3 infeasibility.
    twin_goal_tolerance: how closely each case that touches down with an
        earlier one (soft ground, a start-speed error) meets the goal apex,
        in height [l0] and speed [sqrt(g l0)] alike, as a constraint.
    open_loop_stand_in: where no policy is found (not converged, infeasible
        at every band, or refused by its simulation), the answer is the
        open-loop robust plan of the same cases, solved first as the
        policy's seed (method "robust", no policy): a robot is never left
        without a robust plan for want of a policy (the policy plan was found
        for 5 of 16 pairs of the disturbance study). False: the policy's
        failure is the answer (the study, to measure the method itself).
    """

    gain_terms: int = field(default=4, metadata=NLP_FIELD)
    gain_span: float = field(default=GAIN_SPAN, metadata=NLP_FIELD)
    gain_regularization: float = field(default=0.0, metadata=NLP_FIELD)
    feedback_hessian: str = field(default="lbfgs", metadata=SOLVER_FIELD)
    twin_goal_tolerance: float = field(default=TWIN_GOAL_TOLERANCE, metadata=NLP_FIELD)
    open_loop_stand_in: bool = field(default=True, metadata=SOLVER_FIELD)

    def validate(self, config) -> None:
        super().validate(config)
        if not 1 <= self.gain_terms <= 20:
            raise ValueError(f"gain_terms must be in [1, 20], got {self.gain_terms}")
        if not (math.isfinite(self.gain_span) and 0.05 <= self.gain_span <= 2.0):
            raise ValueError(f"gain_span must be in [0.05, 2], got {self.gain_span}")
        if not (math.isfinite(self.gain_regularization) and self.gain_regularization >= 0):
            raise ValueError("gain_regularization must be >= 0")
        tol = self.twin_goal_tolerance
        if not (math.isfinite(tol) and 0.0 < tol <= 0.1):
            raise ValueError(f"twin_goal_tolerance must be in (0, 0.1], got {tol}")
        if self.feedback_hessian not in ("exact", "lbfgs"):
            raise ValueError(
                f"feedback_hessian must be exact or lbfgs, got {self.feedback_hessian!r}"
            )
        if config.collocation != "hermite_simpson":
            raise ValueError("robust_feedback needs hermite_simpson collocation")

    def robust_part(self) -> RobustOptions:
        return RobustOptions(**{f.name: getattr(self, f.name) for f in fields(RobustOptions)})


def open_loop_config(config):
    """The robust (open-loop) config of the same cases and robust options."""
    robust = config.options.robust_part()
    changed = {f.name: getattr(robust, f.name) for f in fields(RobustOptions)}
    defaults = RobustOptions()
    changed = {k: v for k, v in changed.items() if getattr(defaults, k) != v}
    return config.with_(method=Robust.name, **changed)


class RobustFeedback(Robust):
    name = "robust_feedback"
    fallbacks = ("min_effort", "library")  # the robust plan's own stand-ins
    quick_warm = False
    plans_policy = True
    options_type = FeedbackOptions

    @staticmethod
    def cold_hessian_used(config) -> str:
        return config.feedback_hessian

    def twin_goal_tolerance(self, config) -> float:
        return config.options.twin_goal_tolerance

    def nlp_input(self, builder, config, span):
        return FeedbackInput(builder, config, span)

    def ipopt_options(self, config, mode):
        if config.feedback_hessian == "lbfgs":
            return {"ipopt.hessian_approximation": "limited-memory"}
        return {}

    def solve_cold(self, config, request, deadline):
        """The open-loop robust plan of the same cases, then this NLP from it
        with zero gains; where the twins cannot meet their band, again with
        the band widened (BAND_STEPS), so that a plan that does better than
        the open-loop one is not lost for want of the band asked for; where
        none is found, the open-loop plan itself (open_loop_stand_in)."""
        open_loop = open_loop_config(config)
        _, raw = Robust.solve_cold(self, open_loop, request, deadline)
        if not raw.stats.success:
            return config, raw
        band = config.twin_goal_tolerance
        steps = BAND_STEPS if config.shares_touchdowns else (1.0,)
        for factor in steps:
            cfg = config.with_(twin_goal_tolerance=min(band * factor, MAX_TWIN_BAND))
            x0 = seed_from_open_loop(ipopt.problem_for(cfg), raw)
            out = ipopt.solve(cfg, raw.params, x0, deadline=deadline, cap=BAND_CAP)
            out.stats.hessian = cfg.feedback_hessian
            if out.stats.success or failure_code(out.stats.status) == ErrorCode.TIMEOUT:
                break
        if out.stats.success:
            verify(cfg, out, request)
        timed_out = failure_code(out.stats.status) == ErrorCode.TIMEOUT
        if not out.stats.success and config.open_loop_stand_in and not timed_out:
            raw.stats.status = f"{raw.stats.status}_Without_Policy_{out.stats.status}"
            return open_loop, raw
        return cfg, out

    def read_input(self, config, raw, cases, trajectories, start):
        problem = raw.problem
        values, r0_0, dr0_0 = shared_profile(problem, raw.x)
        knots = np.linspace(0.0, problem.param(raw.params, "span"), len(values))
        acc = interpolant(knots, values, problem.config.linking)
        setpoint = published_profile(config, acc, r0_0, dr0_0)
        policy = read_policy(config, raw)
        residual = 0.0
        for tr, spec in zip(trajectories, config.cases):
            t = np.asarray(tr.time)
            r, v, a = setpoint.evaluate(t)
            flight = np.asarray(tr.phase) == 0  # linked to the feed-forward
            for got, want in ((tr.r0, r), (tr.dr0, v)):
                diff = np.abs(np.asarray(got) - want)[flight]
                residual = max(residual, float(np.max(diff, initial=0.0)))
            tr.accel = [float(u) for u in _case_accel(config, tr, spec, policy, a)]
        raw.stats.linking_residual = residual
        return setpoint, touchdown_schedule(config, trajectories)

    def read_policy(self, config, raw):
        return read_policy(config, raw)


def verify(config, raw, request) -> None:
    """Simulate every case of the solution's plan (the testing simulation
    applies the law on its own leg) and mark the solution failed where one
    falls or ends more than VERIFY_TOLERANCE from the apex its plan predicts.
    Why: high gains give the closed loop modes the stance nodes resolve
    coarsely, and a solve can then live off the discretisation's error
    (measured: start-speed cases planned within 3.6e-3 that simulated to
    5.1e-2)."""
    plan = extract_plan(config, raw, request.start, request.goal)
    worst = 0.0
    for tr, planned in zip(plan.cases, plan.goal_errors()):
        res = simulate_case(plan, tr.case)
        gap = abs(apex_error(res) - max(map(abs, planned)))  # inf where it fell
        worst = max(worst, gap)
    if worst > VERIFY_TOLERANCE:
        raw.stats.success = False
        raw.stats.status = f"Simulation_Disagrees_By_{worst:.1e}"


def read_policy(config, raw) -> FeedbackPolicy:
    problem = raw.problem
    k = STIFFNESS_SCALE * problem.unpack(raw.x, "fb_stiffness").ravel()
    d = DAMPING_SCALE * problem.unpack(raw.x, "fb_damping").ravel()
    return FeedbackPolicy(config.gain_span, [float(v) for v in k], [float(v) for v in d])


def _case_accel(config, tr, spec, policy, feedforward):
    """r0'' at a case's nodes: the feed-forward, the policy's in stance."""
    out = np.array(feedforward, float)
    stance = np.flatnonzero(np.asarray(tr.phase) == 1)
    if not stance.size:
        return out
    ground = spec.ground
    r_td = tr.r0[stance[0]]
    foot_x = tr.x[stance[0]] + r_td * math.sin(tr.theta)
    for i in stance:
        state = [tr.x[i] - foot_x, tr.y[i], tr.vx[i], tr.vy[i]]
        if not ground.rigid:
            state.append(tr.deflection[i])
        deriv, _, length = stance_model(config.model, ground, state, tr.r0[i], tr.dr0[i])
        rate = leg_length_rate(state, deriv)
        out[i] = policy.accel(feedforward[i], tr.time[i] - tr.t_touchdown, length, r_td, rate)
    return out


def seed_from_open_loop(problem, raw) -> np.ndarray:
    """This NLP's vector from an open-loop robust solution of the same cases
    (every variable of that NLP is one of this one's, by name), zero gains."""
    x0 = problem.zeros()
    for name in raw.problem.builder.index:
        if problem.has(name):
            problem.pack(x0, name, raw.problem.unpack(raw.x, name))
    return x0


class FeedbackInput(ProfileInput):
    """ProfileInput, with each case's stance set point integrated from the
    policy (module docstring)."""

    def __init__(self, b, config, span):
        super().__init__(b, config, span)
        self.config = config
        n = config.gain_terms
        ks, ds = MAX_STIFFNESS_GAIN / STIFFNESS_SCALE, MAX_DAMPING_GAIN / DAMPING_SCALE
        self.k = b.var("fb_stiffness", (n, 1), -ks, ks)
        self.d = b.var("fb_damping", (n, 1), -ds, ds)
        gains = (ca.vertsplit(STIFFNESS_SCALE * self.k), ca.vertsplit(DAMPING_SCALE * self.d))
        self.policy = FeedbackPolicy(config.gain_span, *gains)

    def midpoint_setpoint(self, b, phase, j):
        # A set point of the case's own, collocated in constrain_case.
        return b.var(f"{phase.prefix}_mid{j}", (2, 1), -np.inf, np.inf)

    def _feedback(self, case, state, sp, tau, r_td):
        """The policy's part of r0'' at a stance point (its feed-forward aside)."""
        deriv, _, length = stance_model(self.config.model, case.ground, state, sp[0], sp[1])
        rate = leg_length_rate(state, deriv)
        return self.policy.accel(0.0, tau, length, r_td, rate, ca.fmin, ca.fmax)

    def constrain_case(self, b, case):
        p = self.config.model
        descent, stance, ascent = (case.phases[k] for k in ("descent", "stance", "ascent"))
        for j, t_node in enumerate(descent.times()):
            _, vel, pos = self.at(t_node)
            b.equal(descent.setpoint[:, j], ca.vertcat(pos, vel))
        # Stance: the feed-forward (exactly: its acceleration has kinks at
        # the control points, which Hermite-Simpson would integrate with an
        # error of 1e-4) plus the feedback's offset e = r0 - p (collocated:
        # smooth where the gains are).
        sp, h, t_td = stance.setpoint, stance.spacing(), stance.start_time
        r_td = sp[0, 0]
        ff = [self.at(t_td + j * h) for j in range(stance.n)]
        e = [sp[:, j] - ca.vertcat(ff[j][2], ff[j][1]) for j in range(stance.n)]
        b.equal(e[0], 0.0)
        fb = [self._feedback(case, stance.state(j), sp[:, j], j * h, r_td) for j in range(stance.n)]
        accels = [(ff[j][0], fb[j]) for j in range(stance.n)]
        for j in range(stance.n - 1):
            xm, spm = stance.midpoints[j]
            acc_m, vel_m, pos_m = self.at(t_td + (j + 0.5) * h)
            em = spm - ca.vertcat(pos_m, vel_m)
            fbm = self._feedback(case, xm, spm, (j + 0.5) * h, r_td)
            accels.append((acc_m, fbm))
            fa, fb_ = ca.vertcat(e[j][1], fb[j]), ca.vertcat(e[j + 1][1], fb[j + 1])
            fm = ca.vertcat(em[1], fbm)
            b.equal(em, (e[j] + e[j + 1]) / 2 + h / 8 * (fa - fb_))
            b.equal(e[j + 1], e[j] + h / 6 * (fa + 4 * fm + fb_))
        for ff_a, fb_a in accels:
            margin = ACCEL_MARGIN * fb_a**2 / p.accel_max
            b.constrain(p.accel_max - margin - (ff_a + fb_a), 0.0, np.inf)
            b.constrain(p.accel_max - margin + (ff_a + fb_a), 0.0, np.inf)
        self._range(b, p, sp, h, stance.n)
        # Ascent: the feed-forward plus the offset gained in stance, linear.
        t_lo = ascent.start_time
        _, vel_lo, pos_lo = self.at(t_lo)
        off, off_rate = sp[0, -1] - pos_lo, sp[1, -1] - vel_lo
        for j, t_node in enumerate(ascent.times()):
            _, vel, pos = self.at(t_node)
            b.equal(
                ascent.setpoint[:, j],
                ca.vertcat(pos + off + off_rate * (t_node - t_lo), vel + off_rate),
            )
        self._range(b, p, ascent.setpoint, ascent.spacing(), ascent.n)
        b.constrain(self.span - case.end_time(), 0.0, np.inf)
        self._cases.append(case)

    @staticmethod
    def _range(b, p, sp, h, n) -> None:
        """r0 in its range at the nodes, with the margin that covers the
        gaps for |r0''| within its limit; |r0'| within its limit where set."""
        margin = sag(p.accel_max, h)
        for j in range(n):
            b.constrain(sp[0, j] - (p.r0_min + margin), 0.0, np.inf)
            b.constrain((p.r0_max - margin) - sp[0, j], 0.0, np.inf)
            if p.rate_max > 0:
                rate = p.rate_max - p.accel_max * h / 2
                b.constrain(rate - sp[1, j], 0.0, np.inf)
                b.constrain(rate + sp[1, j], 0.0, np.inf)

    def finish(self, b, config, nominal):
        scale = ca.sumsqr(self.k) + ca.sumsqr(self.d)
        b.cost += config.gain_regularization * scale
        return super().finish(b, config, nominal)
