"""The robust ("disturbance aware") plan: the nominal case and the config's
disturbance cases under one shared set-point profile in absolute time (its
control points the decision variables), a pure constraint-satisfaction
problem, every case seeded by the nominal step's minimum-effort solution."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..cases import NOMINAL, CaseSpec, dedupe, own_touchdowns, touchdown_twin
from ..model import FREE_LEG
from ..nlp import ipopt
from ..nlp.problem import PHASES, NlpInput, sag, stop_in_range
from ..nlp.readout import nominal_accel, published_profile
from ..plan import TOUCHDOWN_INTERPOLATION, TouchdownSchedule
from ..requests import ErrorCode, failure_code
from ..setpoint import LINKING_METHODS, TruncatedPowerBasis, interpolant
from .base import NLP_FIELD, SOLVER_FIELD, MethodOptions, PlanMethod, nlp_field_valued
from .min_effort import effort, solve_min_effort

# Cold solves tried in order until one converges, by config.robust_seed:
# (seed, span margin (None: the config's span_margin), iteration cap (None:
# the config's max_iter)). The span fixes where the shared control points
# sit, and whether a cold solve from the nominal seed converges, and in how
# many iterations, changes erratically with it (one wide pair: 14 iterations
# at 1.25, 19 at 1.35, 6 at 1.3; another fails at 1.15 and 1.25 but needs
# 12-15 at 1.1, 1.2, 1.3), while a solve that converges mostly takes 5-15
# (160 wide pairs, every span: 78-89 % converge within 15 iterations, 88-96
# % within 20; a pair that fails at one span fails at another 14-24 % of
# the time against 9 %). So short attempts over eight spans first (the order
# chosen on those pairs), then the cases' own seeds with longer caps, then
# one uncapped. Against four spans capped at 40 (0.13), on 160
# other wide pairs: 95th percentile 0.69 -> 0.61 s, slowest 1.32 -> 0.95 s
# (docs/results.md). "cases" is the order of before (0.9): uncapped, three
# spans.
QUICK_CAP = 20
COLD_ATTEMPTS = {
    "nominal": (
        *(("nominal", m, QUICK_CAP) for m in (None, 1.35, 1.1, 1.3, 1.5, 1.2, 1.15, 1.4)),
        ("cases", None, 40),
        ("cases", 1.5, 60),
        ("cases", 1.1, 60),
        ("cases", None, None),
    ),
    "cases": (("cases", None, None), ("cases", 1.5, None), ("cases", 1.1, None)),
}


# The automatic number of shared control points (control_points 0): per case
# of the robust problem, and at least. Each height case adds two goal
# conditions (apex height and speed) but one free variable of its own (its
# touchdown angle), so a fixed count leaves larger case sets ever less
# freedom. 4 per case is the 20 of the 5 default cases. 12 wide pairs
# (seed 29), cold: 9 cases with 20 solved 7 (median 19.9 s), with 36 solved
# 11 (median 0.72 s); 13 cases with 20 solved 3 of the 4 sweep pairs (20 s
# median), with 52 all 4 (at most 1.0 s) and all 12 wide ones.
CONTROL_POINTS_PER_CASE = 4
MIN_CONTROL_POINTS = 20

# The automatic goal tolerance of the disturbance cases (case_goal_tolerance
# AUTOMATIC): exact up to EXACT_GOAL_CASES cases of their own touchdown (the
# paper; the 5 default cases), CASE_GOAL_TOLERANCE [l0, sqrt(g l0)] beyond.
# Why: the cases are nearly redundant, and ever more so as they grow, so
# their exact goal conditions make a nearly rank-deficient Jacobian: from a
# seed within 5e-5 of every condition (the 5-case plan, the added cases
# simulated under it), the minimum-norm Newton step was 0.6-4 and IPOPT
# took 7-190 iterations. 16 wide pairs (seed 29), 9 cases: exactly, all
# solved, median 0.61 s, max 30.6 s; within 1e-4, median 0.72 s, max 1.6 s;
# within 3e-4, median 0.53 s, max 0.95 s. 13 cases within 3e-4: all 16, at
# most 2.9 s with the simulation; 40 pairs of seed 47: 9 and 13 cases all, at
# most 1.2 s and 4.1 s. Simulated apex errors (11 offsets): at most the band
# plus 1e-5.
AUTOMATIC = -1.0
EXACT_GOAL_CASES = 5
CASE_GOAL_TOLERANCE = 3e-4
# Seeding a cold solve of a long ground-height chain from the plan of every
# other case of it (thinned_seed_above: seeded so above this many chain cases;
# 0, the default: never; THINNED_SEED_ABOVE the count measured). Why: from the
# nominal seed the band's inequalities take a 9-case solve 16-20 iterations
# against 9-10 for 5, each about 2.3x as costly (cases x control points);
# from the thinned plan (solved with the full set's control points, the cases
# between interpolated in drop) the full set takes 2-5. Wide pairs, cold
# plan_step, 9 cases against 5 in one run: seed 901 (30 pairs) median 3.11x
# -> 2.33x, p95 1.47 -> 1.59 s, max 2.08 -> 1.70 s; seed 801 (30) 3.15x ->
# 2.49x, p95 1.45 -> 1.76 s, max 1.93 -> 2.03 s; every plan under 3.2e-4 at
# 21 offsets both ways. A shorter median for a longer p95, and a first call
# that builds the thinned NLP too (about 5 s): off by default
# (docs/results.md, "Nine cases").
THINNED_SEED_ABOVE = EXACT_GOAL_CASES
# The largest curvature of the touchdown angle over the cases' drops
# (touchdown_curvature), [rad / l0^2]. Why: the robust problem has no cost, so
# its solve stops at whichever feasible point its path reaches, and what the
# shared input does between the cases is not in the problem. 12 wide pairs (4
# near the envelope's low corner), each solved on the default path and from 5
# seeds perturbed by 5 % noise: of the 67 plans solved, 7 left an offset in
# +-0.1 over 1e-3 (three 1e-2 and more, one fall) where their five cases met
# the goal exactly; in the three inspected the angles zig-zagged over the
# drop (second differences 1e-2 to 1e-1 rad against 1e-3 on the default
# path). Unperturbed plans of 40 wide pairs have at most 1.1 (median 0.4).
# With a bound of 2, 2 of the 36 plans of the 6 pairs that had gone over were
# over (1.4e-3, 1.6e-3); with 1.5, 1 (1.3e-3), for more rows that bind on
# the default path (docs/results.md, "Accurate between the cases"). Off by
# default (touchdown_curvature 0): with the rows in the NLP the IPOPT paths
# change even where they do not bind, and on one of the tests' requests the
# Newton continuation from the warm-up anchors (solver._continued) then broke
# the profile's range rows at a substep and fell back to a cold solve; the
# warm and prepared paths are to be measured with it before it is the default.
TOUCHDOWN_CURVATURE = 2.0
# Seeds of a robust cold solve: every case from the nominal step's
# minimum-effort solution, or each case from its own.
ROBUST_SEEDS = ("nominal", "cases")
HESSIANS = ("lbfgs", "exact")


@dataclass(frozen=True)
class RobustOptions(MethodOptions):
    """The robust method's own settings (PlannerConfig.options_for("robust");
    a config also answers them by name: config.control_points).

    linking: how the shared control points are interpolated (setpoint.
        LINKING_METHODS): linear (the paper) or cubic.
    control_points: shared control points of the robust input, evenly spaced
        from the apex over span_margin times the longest case of the seed;
        0 (the default): CONTROL_POINTS_PER_CASE per case (of its own
        touchdown), at least MIN_CONTROL_POINTS (control_points_used).
    span_margin: the control span of the first cold attempt, times the
        longest case of the seed.
    case_goal_tolerance: how closely each disturbance case of its own
        touchdown must meet the goal apex, in height [l0] and speed
        [sqrt(g l0)] alike (the nominal case meets it exactly); 0 = exactly
        (the paper), AUTOMATIC (-1, the default): exactly up to
        EXACT_GOAL_CASES such cases, CASE_GOAL_TOLERANCE beyond
        (case_goal_tolerance_used).
    robust_effort_weight: weight of the nominal case's effort in the robust
        problem (the paper uses none: a pure constraint-satisfaction problem).
    control_regularization: weight of the sum of squared shared control values
        in the robust problem (keeps IPOPT's KKT matrix regular).
    limit_samples: the set point's length limits are imposed at this many
        evenly spaced times per control interval over the whole profile,
        with a margin that makes them hold between the samples too.
    robust_seed: how a cold solve is seeded (ROBUST_SEEDS): "nominal"
        (every case starts as the nominal step's minimum-effort solution, the
        control span from its duration) or "cases" (each case from its own
        minimum-effort step, the span from the longest). On 40 wide pairs of a
        sample not tuned on, "nominal" solved 39 and "cases" 38, at a median
        IPOPT solve of 0.16 s against 0.35 s and a largest of 1.5 s against
        5.4 s: the cases' own steps each follow an input of their own, which
        the shared profile must then undo. A cold solve that does not converge
        is tried again with "cases" (Robust.solve_cold).
    cold_hessian: Hessian of IPOPT in a cold solve, "lbfgs" (limited memory)
        or "exact". On the wide sample L-BFGS solved the same pairs with the
        same accuracy, its 95th percentile a third of the exact Hessian's
        (the robust problem has no cost, so the exact Lagrangian Hessian is
        constraint curvature alone, indefinite and costly to factor).
    touchdown_interpolation: how the touchdown schedule goes between the
        cases' touchdowns (plan.TOUCHDOWN_INTERPOLATION). Cases are few (5 by
        default), and what the schedule does between them sets the apex
        errors at the disturbances between the optimised ones. Largest error
        over 41 offsets in +-0.1, 4 pairs: "spline" (not-a-knot cubic)
        1.5e-4, 1.4e-5, 1.0e-5, 4.1e-5; "pchip" (before 0.11) 1.24e-3,
        5.1e-5, 8.0e-5, 4.2e-5; "linear" 1.9e-3, 7.6e-4, 9.4e-4, 1.5e-4.
    touchdown_curvature: the largest |second divided difference| of the
        touchdown angle over the drops [rad / l0^2] of the cases that touch
        down at times of their own and fly alike but for their drop (the
        ground-height chain, touchdown_chain); 0 = no bound (the default).
        Keeps the feasible point a cold solve stops at from one whose shared
        input is right at the cases and wrong between them; TOUCHDOWN_CURVATURE
        (2.0) is the bound measured.
    thinned_seed_above: a cold solve of a case set whose ground-height chain
        (touchdown_chain) has more cases than this starts from the plan of
        every other case of the chain (thinned_seed); 0 = never (the
        default); THINNED_SEED_ABOVE (5) is the count measured. The NLP is
        the same: only where its solve starts.
    """

    linking: str = field(default="linear", metadata=NLP_FIELD)
    control_points: int = field(default=0, metadata=nlp_field_valued("control_points_used"))
    span_margin: float = 1.25
    case_goal_tolerance: float = field(
        default=AUTOMATIC, metadata=nlp_field_valued("case_goal_tolerance_used")
    )
    robust_effort_weight: float = field(default=0.0, metadata=NLP_FIELD)
    control_regularization: float = field(default=0.0, metadata=NLP_FIELD)
    limit_samples: int = field(default=6, metadata=NLP_FIELD)
    robust_seed: str = "nominal"
    cold_hessian: str = field(default="lbfgs", metadata=SOLVER_FIELD)
    touchdown_interpolation: str = "spline"
    touchdown_curvature: float = field(
        default=0.0, metadata=nlp_field_valued("touchdown_chain_used")
    )
    thinned_seed_above: int = 0

    def validate(self, config) -> None:
        if self.linking not in LINKING_METHODS:
            raise ValueError(f"unknown linking {self.linking!r}; use one of {LINKING_METHODS}")
        if not (self.control_points == 0 or 3 <= self.control_points <= 200):
            raise ValueError(
                f"control_points must be 0 (automatic) or in [3, 200], got {self.control_points}"
            )
        tol = self.case_goal_tolerance
        if not (tol == AUTOMATIC or (math.isfinite(tol) and 0.0 <= tol <= 0.01)):
            raise ValueError(
                f"case_goal_tolerance must be -1 (automatic) or in [0, 0.01], got {tol}"
            )
        if not (math.isfinite(self.span_margin) and 1.0 <= self.span_margin <= 3.0):
            raise ValueError(f"span_margin must be in [1, 3], got {self.span_margin}")
        if not 1 <= self.limit_samples <= 50:
            raise ValueError(f"limit_samples must be in [1, 50], got {self.limit_samples}")
        if self.touchdown_interpolation not in TOUCHDOWN_INTERPOLATION:
            raise ValueError(
                f"touchdown_interpolation must be one of {TOUCHDOWN_INTERPOLATION}, "
                f"got {self.touchdown_interpolation!r}"
            )
        if not 0 <= self.thinned_seed_above <= 200:
            raise ValueError(
                f"thinned_seed_above must be in [0, 200] (0: never), got {self.thinned_seed_above}"
            )
        curv = self.touchdown_curvature
        if not (math.isfinite(curv) and 0.0 <= curv <= 100.0):
            raise ValueError(f"touchdown_curvature must be in [0, 100] (0: none), got {curv}")
        if self.robust_seed not in ROBUST_SEEDS:
            raise ValueError(f"robust_seed must be one of {ROBUST_SEEDS}, got {self.robust_seed!r}")
        if self.cold_hessian not in HESSIANS:
            raise ValueError(f"cold_hessian must be one of {HESSIANS}, got {self.cold_hessian!r}")


class Robust(PlanMethod):
    name = "robust"
    plans_disturbances = True
    fallbacks = ("min_effort", "library")  # the paper's plan, then a stored one
    # The robust problem has no cost, so its multipliers, and with them the
    # Lagrangian Hessian, are near zero at a solution: an L-BFGS attempt first.
    quick_warm = True
    options_type = RobustOptions
    derived = (
        "control_points_used",
        "case_goal_tolerance_used",
        "cold_hessian_used",
        "touchdown_chain_used",
    )

    def cases(self, config) -> tuple:
        return (NOMINAL, *dedupe(config.disturbances))

    @staticmethod
    def control_points_used(config) -> int:
        """The shared control points: control_points, or where it is 0,
        CONTROL_POINTS_PER_CASE per case of its own touchdown, at least
        MIN_CONTROL_POINTS. A case that touches down with an earlier one
        shares that one's leg angle and meets its goal within a slack, so it
        adds no hard goal condition; and the staged seed of such a set
        (staged_seed) solves its own-touchdown cases alone with the same
        count."""
        if config.control_points:
            return config.control_points
        return max(MIN_CONTROL_POINTS, CONTROL_POINTS_PER_CASE * config.own_touchdown_cases)

    @staticmethod
    def case_goal_tolerance_used(config) -> float:
        """How closely the disturbance cases of their own touchdown meet the
        goal apex: case_goal_tolerance, or where it is AUTOMATIC, 0 up to
        EXACT_GOAL_CASES of them and CASE_GOAL_TOLERANCE beyond. (A case that
        touches down with an earlier one meets its goal within a slack.)"""
        if config.case_goal_tolerance != AUTOMATIC:
            return config.case_goal_tolerance
        return 0.0 if config.own_touchdown_cases <= EXACT_GOAL_CASES else CASE_GOAL_TOLERANCE

    def case_goal_tolerance(self, config) -> float:
        return self.case_goal_tolerance_used(config)

    @staticmethod
    def touchdown_chain_used(config) -> tuple:
        """(bound, case indices) of the touchdown-curvature rows, the NLP's
        key for them: the bound and touchdown_chain's order, () where the
        bound is 0 or the chain has fewer than three cases."""
        chain = touchdown_chain(config.cases) if config.touchdown_curvature > 0 else ()
        return (config.touchdown_curvature, chain) if len(chain) >= 3 else ()

    @staticmethod
    def cold_hessian_used(config) -> str:
        """The Hessian of a cold solve: cold_hessian, except "exact" where
        cases share a touchdown: L-BFGS then ran out of iterations on the
        wide sample."""
        return "exact" if config.shares_touchdowns else config.cold_hessian

    def nlp_input(self, builder, config, span):
        return ProfileInput(builder, config, span)

    def ipopt_options(self, config, mode):
        if mode == ipopt.COLD and config.cold_hessian_used == "lbfgs":
            return {"ipopt.hessian_approximation": "limited-memory"}
        return {}

    def solve_cold(self, config, request, deadline):
        """Cold solves (COLD_ATTEMPTS) until one converges or the time runs out."""
        start, goal, leg = request.start, request.goal, request.leg
        # The caps are for the 5 cases of the default set; larger sets take more
        # iterations (9 cases: median 20 against 10).
        scale = max(1.0, len(config.cases) / 5)
        # Every attempt seeds from the same nominal step: solved once.
        nominal = _nominal_step(config, start, goal, deadline, leg)
        tried = {}
        for seed, margin, cap in COLD_ATTEMPTS[config.robust_seed]:
            cfg = config.with_(robust_seed=seed, span_margin=margin or config.span_margin)
            cap = None if cap is None else round(cap * scale)
            if _tried_already(tried, (seed, cfg.span_margin), cap):
                continue  # a span_margin of the config's own that the list names too
            raw = solve_robust_cold(cfg, start, goal, deadline, leg, cap, nominal)
            if raw.stats.success or failure_code(raw.stats.status) == ErrorCode.TIMEOUT:
                break
        return cfg, raw

    def read_input(self, config, raw, cases, trajectories, start):
        setpoint, residual = _shared_setpoint(raw, trajectories)
        raw.stats.linking_residual = residual
        return setpoint, touchdown_schedule(config, trajectories)


# -- the NLP's input: one shared profile ----------------------------------------------
class ProfileInput(NlpInput):
    """The shared set-point profile: control values at fixed fractions of the
    span, interpolated (config.linking) and integrated exactly; every case's
    node set points are linked to it. No per-node input variables: linking
    one would add a constraint that is only C0 in the node time, kinked at
    every control point."""

    def __init__(self, b, config, span):
        p = config.model
        m = config.control_points_used
        # Knots at fixed fractions of the span; the span is an NLP parameter so
        # the knot times are constants to the solver.
        self.values = b.var("ctrl_accel", (m, 1), -p.accel_max, p.accel_max)
        self.r0_0 = b.var("ctrl_r0_0", (1, 1), p.r0_min, p.r0_max)
        self.dr0_0 = b.var("ctrl_dr0_0", (1, 1), -20.0, 20.0)
        self.basis = TruncatedPowerBasis.build(np.linspace(0.0, 1.0, m), config.linking)
        # The truncated-power weights, shared by every node's expression.
        self.weights = ca.mtimes(ca.DM(self.basis.coeff), self.values)
        self.span = span
        self._profile = _profile_function(self.basis)
        self._cases = []  # every case's block, as constrain_case meets them

    def at(self, t):
        """Shared acceleration, set-point velocity and position at time t."""
        return self._profile(t, self.weights, self.r0_0, self.dr0_0, self.span)

    def node_accel(self, b, phase):
        return ca.horzcat(*(self.at(t)[0] for t in phase.times()))

    def midpoint_setpoint(self, b, phase, j):
        # A variable linked to the profile keeps the Hessian of the dynamics
        # sparse (the profile itself depends on every control point).
        mid = b.var(f"{phase.prefix}_mid{j}", (2, 1), -np.inf, np.inf)
        _, vel, pos = self.at(phase.start_time + (j + 0.5) * phase.spacing())
        b.equal(mid, ca.vertcat(pos, vel))
        return mid

    def constrain_case(self, b, case):
        """Input linking: every node's set point equals the shared profile.

        The paper links only the inputs and lets each case integrate its own
        set point; linking the set point (integrated exactly from the shared
        profile) removes the drift between cases that aliasing otherwise
        causes. The case must end within the span."""
        for phase in case.phases.values():
            for j, t_node in enumerate(phase.times()):
                _, vel, pos = self.at(t_node)
                b.equal(phase.setpoint[:, j], ca.vertcat(pos, vel))
        b.constrain(self.span - case.end_time(), 0.0, np.inf)
        self._cases.append(case)

    def finish(self, b, config, nominal):
        # Control points past the longest case touch no constraint; a tiny
        # convex term keeps the KKT matrix regular there (without it IPOPT can
        # spend most of a solve on Hessian regularisation).
        b.cost += config.control_regularization * ca.sumsqr(self.values)
        if config.robust_effort_weight > 0:
            b.cost += config.robust_effort_weight * effort(nominal)
        self._limits(b, config)
        self._touchdown_curvature(b, config)
        return ca.vertcat(self.r0_0, self.dr0_0)

    def _touchdown_curvature(self, b, config) -> None:
        """|second divided difference of the angle over the drops| within
        the bound, for each three neighbours of the chain (the drops are the
        NLP's parameters, so one NLP serves every set of that order)."""
        used = config.touchdown_chain_used
        if not used:
            return
        bound, chain = used
        blocks = [self._cases[i] for i in chain]
        drops = [CaseSpec.start_in_frame(c.spec, 0.0, 0.0)[0] for c in blocks]
        for k in range(1, len(blocks) - 1):
            d0, d1, d2 = drops[k - 1 : k + 2]
            a0, a1, a2 = (c.theta for c in blocks[k - 1 : k + 2])
            curvature = 2.0 * ((a2 - a1) / (d2 - d1) - (a1 - a0) / (d1 - d0)) / (d2 - d0)
            b.constrain(curvature, -bound, bound)

    def _limits(self, b, config) -> None:
        """r0 in its range over the whole profile [0, span], not only at the
        nodes: at fixed fractions of the span (linear constraints on the
        control values), with the margin that covers the gaps; r0'' within its
        limit at the same samples for cubic linking (linear linking never
        exceeds its control values); |r0'| within its limit (where the model
        has one) at the same samples, with its margin."""
        p = config.model
        n = (config.control_points_used - 1) * config.limit_samples + 1
        margin = sag(p.accel_max, self.span / (n - 1))
        # |r0'| moves at most accel_max h / 2 from the nearest sample.
        rate = p.rate_max - p.accel_max * self.span / (n - 1) / 2
        for f in np.linspace(0.0, 1.0, n):
            acc, vel, pos = self.at(f * self.span)
            b.constrain(pos - (p.r0_min + margin), 0.0, np.inf)
            b.constrain((p.r0_max - margin) - pos, 0.0, np.inf)
            if config.linking != "linear":
                b.constrain(acc, -p.accel_max, p.accel_max)
            if p.rate_max > 0:  # no rows without a rate limit: the paper's NLP
                b.constrain(rate - vel, 0.0, np.inf)
                b.constrain(rate + vel, 0.0, np.inf)
        _, vel, pos = self.at(self.span)
        stop_in_range(b, config, pos, vel)


def _profile_function(basis: TruncatedPowerBasis) -> ca.Function:
    """(t, truncated-power weights, r0, r0' at the apex, span) -> (r0'', r0',
    r0) at t, as one CasADi function: called on the NLP's symbols it expands
    in C++ (building each node's expression in Python ops took 5.5 of the 6.3
    s that the default robust NLP took to build)."""
    t, span = ca.SX.sym("t"), ca.SX.sym("span")
    weights = ca.SX.sym("weights", len(basis.terms))
    r0_0, dr0_0 = ca.SX.sym("r0_0"), ca.SX.sym("dr0_0")
    # Rescale: a profile on knots span*fractions is the unit profile of
    # t/span, with each integration bringing one factor of span.
    w = ca.vertsplit(weights)
    s = t / span
    acc = basis.evaluate(w, s, 0, ca.fmax)
    vel = dr0_0 + span * basis.evaluate(w, s, 1, ca.fmax)
    pos = r0_0 + dr0_0 * t + span**2 * basis.evaluate(w, s, 2, ca.fmax)
    return ca.Function("profile", [t, weights, r0_0, dr0_0, span], [acc, vel, pos])


def touchdown_schedule(config, trajectories) -> TouchdownSchedule:
    """The schedule through the cases' touchdowns (time, angle); cases of
    equal drop share one touchdown: one point."""
    own = [trajectories[i] for i in own_touchdowns(config.cases)]
    pts = sorted((t.t_touchdown, t.theta) for t in own)
    times, angles = [p[0] for p in pts], [p[1] for p in pts]
    return TouchdownSchedule(times, angles, config.touchdown_interpolation)


def touchdown_chain(cases) -> tuple:
    """Indices of the cases (nominal first) that touch down at times of
    their own and fly like the nominal case but for their drop, in the
    order of their drops (for today's kinds: the ground-height cases)."""
    flight = cases[0].touchdown_key()[1:]
    own = [i for i in own_touchdowns(cases) if cases[i].touchdown_key()[1:] == flight]
    return tuple(sorted(own, key=lambda i: cases[i].touchdown_key()[0]))


# -- reading the shared profile back ----------------------------------------------------
def shared_profile(problem, x: np.ndarray) -> tuple:
    """(control values, r0 at the apex, r0' at the apex) of a robust solution."""
    values = problem.unpack(x, "ctrl_accel").ravel()
    r0_0 = float(problem.unpack(x, "ctrl_r0_0")[0, 0])
    dr0_0 = float(problem.unpack(x, "ctrl_dr0_0")[0, 0])
    return values, r0_0, dr0_0


def _shared_setpoint(raw, trajectories):
    problem = raw.problem
    values, r0_0, dr0_0 = shared_profile(problem, raw.x)
    knots = np.linspace(0.0, problem.param(raw.params, "span"), len(values))
    acc = interpolant(knots, values, problem.config.linking)
    setpoint = published_profile(problem.config, acc, r0_0, dr0_0)
    # The robust input is the profile itself; a node's set point is linked to
    # it. How far the node set points sit from it:
    residual = 0.0
    for tr in trajectories:
        r, v, a = setpoint.evaluate(np.asarray(tr.time))
        tr.accel = [float(u) for u in a]
        for got, want in ((tr.r0, r), (tr.dr0, v)):
            residual = max(residual, float(np.max(np.abs(np.asarray(got) - want))))
    return setpoint, residual


# -- seeds and the cold solve -------------------------------------------------------------
def _tried_already(tried: dict, attempt: tuple, cap) -> bool:
    """Whether attempt (seed, span margin) ran already with a cap at least
    cap (None: uncapped); records it otherwise."""
    if attempt in tried and (tried[attempt] is None or (cap is not None and tried[attempt] >= cap)):
        return True
    tried[attempt] = cap
    return False


def _nominal_step(config, start, goal, deadline, leg):
    """The nominal step's minimum-effort solution (a RawSolution); without it
    there is no seed, and usually no robust plan: PlanningError."""
    nominal = solve_min_effort(config, start, goal, leg=leg, deadline=deadline)
    if not nominal.stats.success:
        raise ipopt.solve_failure(
            nominal.stats,
            "while seeding the robust solve",
            "the nominal step alone did not converge",
        )
    return nominal


def robust_seed(config, start, goal, deadline=None, leg=None, nominal=None):
    """(x0, params) of a cold robust solve (config.robust_seed): every case
    seeded with the nominal step's minimum-effort solution ("nominal"), or
    each with its own minimum-effort step from the nominal leg state (the
    given one, or the nominal step's free choice: "cases"); a soft-ground
    case deflected statically under its seed's force. nominal: the nominal
    step's RawSolution where the caller has it (solved here otherwise)."""
    nominal = nominal or _nominal_step(config, start, goal, deadline, leg)
    nom_case = nominal.problem.read_case(nominal.x, 0)
    nominal_leg = tuple(nom_case["descent"]["setpoint"][:, 0])  # the given one, if given
    problem = ipopt.problem_for(config)
    x0 = problem.zeros()
    durations = []
    # By the start in the case's own frame: cases that start alike (a ground
    # offset and the equal start-height error) share one minimum-effort solve.
    rigid_seeds = {tuple(start): nom_case}
    for c, spec in enumerate(config.cases):
        case_start = spec.start(start) if config.robust_seed == "cases" else tuple(start)
        if case_start not in rigid_seeds:
            seed = solve_min_effort(config, case_start, goal, nominal_leg, nominal.x, deadline)
            ok = seed.stats.success
            rigid_seeds[case_start] = seed.problem.read_case(seed.x, 0) if ok else nom_case
        case = spec.seed_case(config.model, rigid_seeds[case_start])
        problem.fill_case(x0, c, case)
        durations.append(sum(case[n]["duration"] for n in PHASES))
    span = config.span_margin * max(durations)
    knots = np.linspace(0.0, span, config.control_points_used)
    problem.pack(x0, "ctrl_accel", np.interp(knots, *nominal_accel(nom_case))[:, None])
    problem.pack(x0, "ctrl_r0_0", nominal_leg[0])
    problem.pack(x0, "ctrl_dr0_0", nominal_leg[1])
    return x0, problem.params(start, goal, config.cases, span=span, leg=leg or FREE_LEG)


def staged_seed(config, start, goal, deadline=None, leg=None, nominal=None):
    """(x0, params) for a problem whose cases share touchdowns, from the robust
    plan of its own-touchdown cases alone (a problem without slacks, solved
    as fast as the height cases): each sharing case starts from its twin's
    solution (soft ground deflected statically), the profile from the shared
    one. On 6 wide pairs (height+impedance) this cut the slowest cold solve
    from 16.6 s to 3.8 s and the median from 2.9 s to 2.4 s. None when the
    inner plan does not solve (the caller then seeds case by case)."""
    own = own_touchdowns(config.cases)
    inner = config.with_(disturbances=tuple(config.cases[i] for i in own[1:]))
    raw = solve_robust_cold(inner, start, goal, deadline, leg, nominal=nominal)
    if not raw.stats.success:
        return None
    problem = ipopt.problem_for(config)
    x0 = problem.zeros()
    for c, spec in enumerate(config.cases):
        case = raw.problem.read_case(raw.x, own.index(touchdown_twin(config.cases, c)))
        case = spec.seed_case(config.model, case)
        problem.fill_case(x0, c, case)
    return _with_profile_of(config, raw, problem, x0, start, goal, leg)


def thinned_chain(config) -> tuple:
    """Indices of the ground-height chain's cases (touchdown_chain) a thinned
    seed keeps, nominal first: the nominal case, every other case counted
    outward from it, and both ends; () where the chain has at most
    thinned_seed_above cases (or that is 0)."""
    chain = touchdown_chain(config.cases)
    above = config.thinned_seed_above
    if not above or len(chain) <= above:
        return ()
    at = chain.index(0)
    kept = {i for p, i in enumerate(chain) if (p - at) % 2 == 0} | {chain[0], chain[-1]}
    return tuple(sorted(kept))


def thinned_seed(config, start, goal, deadline=None, leg=None, nominal=None, cap=None):
    """(x0, params) for a case set with a long ground-height chain, from the
    robust plan of the chain thinned (thinned_chain, with every case outside
    the chain): each case kept starts from its own solution, each case between
    from the two kept neighbours of its chain interpolated linearly in drop,
    the profile as it is (the thinned problem has this one's control points,
    so the cases kept start feasible). cap:
    the full set's iteration cap, scaled to the thinned set's cases (the
    thinned problem, with the full set's control points, took 61-68
    iterations on some pairs where it mostly takes about 10). None when the
    thinned plan does not solve (the caller then seeds from the nominal
    step)."""
    cases = config.cases
    kept = set(thinned_chain(config))
    chain = touchdown_chain(cases)
    inner_idx = [i for i in range(len(cases)) if i in kept or i not in chain]
    inner = config.with_(
        disturbances=tuple(cases[i] for i in inner_idx[1:]),
        control_points=config.control_points_used,
    )
    inner_cap = None if cap is None else max(1, round(cap * len(inner.cases) / len(cases)))
    raw = solve_robust_cold(inner, start, goal, deadline, leg, inner_cap, nominal)
    if not raw.stats.success:
        return None
    solved = {i: raw.problem.read_case(raw.x, k) for k, i in enumerate(inner_idx)}
    drop = {i: cases[i].touchdown_key()[0] for i in chain}
    problem = ipopt.problem_for(config)
    x0 = problem.zeros()
    for c in range(len(cases)):
        if c in solved:
            case = solved[c]
        else:  # between two kept cases of the chain (its ends are kept)
            p = chain.index(c)
            lo = next(chain[q] for q in range(p - 1, -1, -1) if chain[q] in kept)
            hi = next(chain[q] for q in range(p + 1, len(chain)) if chain[q] in kept)
            w = (drop[c] - drop[lo]) / (drop[hi] - drop[lo])
            case = _blend(solved[lo], solved[hi], w)
        problem.fill_case(x0, c, case)
    return _with_profile_of(config, raw, problem, x0, start, goal, leg)


def _with_profile_of(config, raw, problem, x0, start, goal, leg):
    """(x0, params) of config's cases: x0 with the shared profile and control
    span of raw, a solution of another case set with the same control points."""
    for name in ("ctrl_accel", "ctrl_r0_0", "ctrl_dr0_0"):
        problem.pack(x0, name, raw.problem.unpack(raw.x, name))
    span = raw.problem.param(raw.params, "span")
    return x0, problem.params(start, goal, config.cases, span=span, leg=leg or FREE_LEG)


def _blend(a, b, w: float):
    """(1 - w) a + w b over a case's nested per-phase arrays."""
    if isinstance(a, dict):
        return {k: _blend(a[k], b[k], w) for k in a}
    return (1.0 - w) * np.asarray(a, float) + w * np.asarray(b, float)


def solve_robust_cold(config, start, goal, deadline=None, leg=None, cap=None, nominal=None):
    """One cold robust solve (a RawSolution), of at most cap iterations:
    staged where cases share touchdowns, from the thinned plan where the
    ground-height chain is long (thinned_seed_above), else seeded as
    config.robust_seed says (nominal: the nominal step's RawSolution, if
    solved already)."""
    seed = None
    if len(own_touchdowns(config.cases)) < len(config.cases):
        seed = staged_seed(config, start, goal, deadline, leg, nominal)
    elif thinned_chain(config):
        seed = thinned_seed(config, start, goal, deadline, leg, nominal, cap)
    x0, params = seed or robust_seed(config, start, goal, deadline, leg, nominal)
    raw = ipopt.solve(config, params, x0, deadline=deadline, cap=cap)
    raw.stats.hessian = config.cold_hessian_used
    return raw
