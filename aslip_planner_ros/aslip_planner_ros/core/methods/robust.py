"""The robust ("disturbance aware") plan: the nominal case and the config's
disturbance cases under one shared set-point profile in absolute time (its
control points the decision variables), a pure constraint-satisfaction
problem, every case seeded by the nominal step's minimum-effort solution."""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..cases import NOMINAL, dedupe, own_touchdowns, touchdown_twin
from ..model import FREE_LEG
from ..nlp import ipopt
from ..nlp.problem import PHASES, NlpInput, sag, stop_in_range
from ..nlp.readout import nominal_accel, published_profile
from ..plan import TouchdownSchedule
from ..requests import ErrorCode, failure_code
from ..setpoint import TruncatedPowerBasis, interpolant
from .base import PlanMethod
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


class Robust(PlanMethod):
    name = "robust"
    plans_disturbances = True
    fallbacks = ("min_effort", "library")  # the paper's plan, then a stored one
    # The robust problem has no cost, so its multipliers, and with them the
    # Lagrangian Hessian, are near zero at a solution: an L-BFGS attempt first.
    quick_warm = True

    def cases(self, config) -> tuple:
        return (NOMINAL, *dedupe(config.disturbances))

    def nlp_input(self, builder, config, span):
        return ProfileInput(builder, config, span)

    def ipopt_options(self, config, mode):
        if mode == ipopt.COLD and config.cold_hessian_used == "lbfgs":
            return {"ipopt.hessian_approximation": "limited-memory"}
        return {}

    def solve_cold(self, config, start, goal, deadline, leg):
        """Cold solves (COLD_ATTEMPTS) until one converges or the time runs out."""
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
        # Cases of equal drop share one touchdown (time and angle): one point.
        own = [trajectories[i] for i in own_touchdowns(config.cases)]
        pts = sorted((t.t_touchdown, t.theta) for t in own)
        times, angles = [p[0] for p in pts], [p[1] for p in pts]
        return setpoint, TouchdownSchedule(times, angles, config.touchdown_interpolation)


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

    def finish(self, b, config, nominal):
        # Control points past the longest case touch no constraint; a tiny
        # convex term keeps the KKT matrix regular there (without it IPOPT can
        # spend most of a solve on Hessian regularisation).
        b.cost += config.control_regularization * ca.sumsqr(self.values)
        if config.robust_effort_weight > 0:
            b.cost += config.robust_effort_weight * effort(nominal)
        self._limits(b, config)
        return ca.vertcat(self.r0_0, self.dr0_0)

    def _limits(self, b, config) -> None:
        """r0 in its range over the whole profile [0, span], not only at the
        nodes: at fixed fractions of the span (linear constraints on the
        control values), with the margin that covers the gaps; r0'' within its
        limit at the same samples for cubic linking (linear linking never
        exceeds its control values)."""
        p = config.model
        n = (config.control_points_used - 1) * config.limit_samples + 1
        margin = sag(p.accel_max, self.span / (n - 1))
        for f in np.linspace(0.0, 1.0, n):
            acc, _, pos = self.at(f * self.span)
            b.constrain(pos - (p.r0_min + margin), 0.0, np.inf)
            b.constrain((p.r0_max - margin) - pos, 0.0, np.inf)
            if config.linking != "linear":
                b.constrain(acc, -p.accel_max, p.accel_max)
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
    return x0, problem.params(start, goal, span=span, leg=leg or FREE_LEG)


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
    for name in ("ctrl_accel", "ctrl_r0_0", "ctrl_dr0_0"):
        problem.pack(x0, name, raw.problem.unpack(raw.x, name))
    span = raw.problem.param(raw.params, "span")
    return x0, problem.params(start, goal, span=span, leg=leg or FREE_LEG)


def solve_robust_cold(config, start, goal, deadline=None, leg=None, cap=None, nominal=None):
    """One cold robust solve (a RawSolution), of at most cap iterations:
    staged where cases share touchdowns, else seeded as config.robust_seed
    says (nominal: the nominal step's RawSolution, if solved already)."""
    seed = None
    if len(own_touchdowns(config.cases)) < len(config.cases):
        seed = staged_seed(config, start, goal, deadline, leg, nominal)
    x0, params = seed or robust_seed(config, start, goal, deadline, leg, nominal)
    raw = ipopt.solve(config, params, x0, deadline=deadline, cap=cap)
    raw.stats.hessian = config.cold_hessian_used
    return raw
