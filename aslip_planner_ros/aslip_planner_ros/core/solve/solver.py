"""Solve strategy: warm starts, deadlines, leg resets and fallbacks.

The other jobs live in their own modules: request checks and error codes in
`requests` (no CasADi), IPOPT plumbing and caches in `ipopt`, each method's
NLP input, seed and cold solve in `methods`, the plan read-out in `readout`.
This module is the planner's entry point (plan_step; planner.Planner owns
the built solvers for a caller that keeps them).
"""

from __future__ import annotations

import math

import numpy as np

from ..config import FALLBACKS, PlannerConfig
from ..methods import stored_method_names
from ..methods.min_effort import solve_min_effort
from ..model import FREE_LEG
from ..nlp import ipopt
from ..nlp.ipopt import (
    FEASIBLE_AT_DEADLINE,
    FEASIBLE_STOP,
    SOLVED_VIOLATION,
    WARM,
    WARM_LBFGS,
    Deadline,
    RawSolution,
    solve_failure,
)
from ..nlp.readout import extract_plan
from ..plan import Plan, SolverStats
from ..requests import ErrorCode, PlanningError, RequestLimits, StepRequest, check_apex

__all__ = [
    "ErrorCode",
    "PlanningError",
    "RequestLimits",
    "check_apex",
    "plan_step",
    "plan_step_raw",
    "plan_request_raw",
    "prepare",
    "solve_failure",
    "solve_min_effort",
]

# The warm attempt that corrects a stored solution by Newton steps on the
# constraints (nlp/corrector.py) instead of running IPOPT, and the status of
# one that did not reach a solution.
NEWTON = "newton"
NEWTON_STOPPED = "Newton_Stopped"
# Status of a request solved by chord steps from a factorised prepared step.
CHORD_SOLVED = "Chord_Solved"
# Library entries the corrector starts from, nearest first, before any IPOPT
# run. 200 wide requests, the 361-entry library: the nearest entry's
# correction solved 173-180 of them, the next five the rest; a correction that
# fails costs 16-18 ms (median), an IPOPT warm start 45-50.
NEWTON_ENTRIES = 6

# The warm attempt by continuation from a recent solution (_continued), and
# the status of a request it solved.
CONTINUATION = "continuation"
CONTINUED = "Continuation_Solved"
# The continuation: from the nearest recent solution, the request's start and
# goal are reached in equal substeps of at most this per component (height
# [l0], speed [sqrt(g l0)]), each corrected by Newton steps from the one
# before. The first step into a new goal (a cold solve of 0.25-0.7 s here,
# 1-2.6 s beside two busy processes) and its hold step are far from every
# warm start (recent.NEAR). On 8 random goal changes, the hold step from the
# step into its goal: Newton at once 6/8, in two substeps 8/8, 67-76 ms
# against 254-483 ms cold; bench/continuation.py has the whole path's figures.
CONTINUATION_STEP = (0.05, 0.25)
CONTINUATION_SUBSTEPS = 4  # farthest continuation tried, in substeps

# Time kept back from a request's budget for its fallback plan and read-out [s]:
# a minimum-effort solve takes 25-65 ms here (the wide sample's large changes).
FALLBACK_RESERVE_S = 0.1
# The fallback is stopped no earlier than this after the robust attempt [s]: a
# plan somewhat late beats none (the budget's end alone cut off slow ones).
FALLBACK_MIN_S = 0.5


def make_params(config, start, goal, span=1.0, leg=FREE_LEG) -> np.ndarray:
    return ipopt.problem_for(config).params(start, goal, config.cases, span=span, leg=leg)


def prepare(
    config: PlannerConfig, library=None, leg_states=False, warm=False, stateless=True
) -> None:
    """Build every NLP and IPOPT solver a request may need, so that none pays
    for it (building the robust solvers takes seconds): the cold path's (which
    includes the minimum-effort fallback's), by planning one step, and the warm
    modes' when the library serves config or warm is set (warm starts from
    recent solutions, recent.RecentSolutions); with leg_states, the same again
    for requests that give the start leg state (their constraints differ),
    first, and without stateless only those (half the time: a reserve solver
    process, whose node plans from leg states)."""
    legs = (FREE_LEG, None) if leg_states else (None,)
    for leg in legs if stateless else legs[:1]:
        try:
            plan_step(config, (1.1, 1.0), (1.1, 1.0), leg=leg)
        except PlanningError:
            pass  # the solvers are built whether or not this step converges
        cfg = config.with_(fixed_start_leg=leg is not None)
        if warm or (library is not None and library.serves(cfg)):
            for mode in (WARM_LBFGS, WARM) if cfg.quick_warm_used else (WARM,):
                ipopt.solver_for(cfg, mode)
            if newton_used(cfg):
                ipopt.corrector_for(cfg)


def check_library(config: PlannerConfig, library) -> None:
    """LibraryError unless the library's entries, for each method whose NLP
    it serves, have that NLP's numbers of variables and constraints."""
    for method in stored_method_names():
        cfg = config.with_(method=method)
        if library.serves(cfg):
            nlp = ipopt.problem_for(cfg).nlp
            library.check_widths(method, nlp["x"].numel(), nlp["g"].numel())


def plan_step(
    config: PlannerConfig, start, goal, library=None, budget_s=None, fallback="none", leg=None
) -> Plan:
    """Plan one step from an apex to the next. Raises PlanningError.

    With a GaitLibrary built for the same configuration, the solve starts from
    the nearest library solutions (primal and dual); if none of those
    converges it falls back to the cold path, so a library never loses a plan.

    budget_s bounds the whole call (wall clock). When the robust plan is not
    ready in time the answer is PlanningError TIMEOUT; with fallback
    "min_effort" or "library" the error carries a fallback plan of that kind
    (Plan.fallback says which; it is not robust to ground height errors).

    leg = (r0, r0') starts the step from that leg state (the actuator's at the
    start apex, so that the plan continues the one before it) instead of a
    free one the step must return to; both methods, every robust case.
    """
    return plan_step_raw(config, start, goal, library, budget_s, fallback, leg)[0]


def plan_step_raw(
    config: PlannerConfig,
    start,
    goal,
    library=None,
    budget_s=None,
    fallback="none",
    leg=None,
    leg_reset=True,
):
    """plan_step, returning (plan, the RawSolution it was read from); with
    leg_reset False, no free-leg retry when no plan starts from leg."""
    request = StepRequest(start, goal, leg, budget_s)
    return plan_request_raw(config, request, library, fallback, leg_reset)


def plan_request_raw(
    config: PlannerConfig, request: StepRequest, library=None, fallback="none", leg_reset=True
):
    """(plan, RawSolution) of a StepRequest: plan_step_raw's, the request's
    budget bounding the whole call."""
    try:
        config.validate()
    except ValueError as exc:
        raise PlanningError(ErrorCode.INVALID_PARAMETERS, str(exc)) from None
    budget_s = request.budget_s
    _check_budget(budget_s, fallback)
    request = request.checked(config.model, config.apex_limits)
    stand_in = fallback in config.plan_method.fallbacks  # the method offers that one
    reserve = FALLBACK_RESERVE_S if stand_in else 0.0
    final = Deadline(budget_s)
    deadline = Deadline(None if budget_s is None else budget_s - reserve)
    try:
        return _solve_from_leg(config, request, library, deadline, leg_reset)
    except PlanningError as exc:
        if stand_in and exc.code == ErrorCode.TIMEOUT:
            left = Deadline(max(final.left(), FALLBACK_MIN_S))
            cfg = config.with_(fixed_start_leg=request.leg is not None)
            exc.fallback = _fallback(cfg, request, library, fallback, left)
        raise


def _check_budget(budget_s, fallback: str) -> None:
    if fallback not in FALLBACKS:
        raise PlanningError(
            ErrorCode.INVALID_PARAMETERS,
            f"fallback must be one of {FALLBACKS}, got {fallback!r}",
        )
    b = budget_s
    if b is not None and not (np.isfinite(b) and b > 0):
        raise PlanningError(
            ErrorCode.INVALID_PARAMETERS, f"time budget must be a positive number, got {b!r}"
        )


# Failures after which a step that was asked to start from a given leg state
# is planned again from a free one (the leg then jumps: Plan.start_leg "reset").
LEG_RESET_CODES = (ErrorCode.INFEASIBLE, ErrorCode.NOT_CONVERGED)


def _solve_from_leg(config, request: StepRequest, library, deadline, leg_reset=True):
    """_solve from the request's leg state; when no plan starts from it (after
    a large apex error, say), from a free leg, flagged, rather than no plan."""
    if request.leg is None:
        return _solve(config.with_(fixed_start_leg=False), request, library, deadline)
    try:
        plan, raw = _solve(config.with_(fixed_start_leg=True), request, library, deadline)
    except PlanningError as exc:
        if not leg_reset or exc.code not in LEG_RESET_CODES or deadline.passed():
            raise
        free = config.with_(fixed_start_leg=False)
        plan, raw = _solve(free, request.with_leg(None), library, deadline)
        plan.start_leg = "reset"
        return plan, raw
    plan.start_leg = "given"
    return plan, raw


def _solve(config, request: StepRequest, library, deadline):
    start, goal, leg = request.start, request.goal, request.leg
    raw = _chord_solve(config, request, library, deadline)
    if raw is not None:
        return finish(config, raw, start, goal), raw
    if library is not None and library.serves(config):
        entries = library.nearest(config.method, start, goal, config=config)
        near = []
        if newton_used(config):
            near = library.nearest(config.method, start, goal, k=NEWTON_ENTRIES, config=config)
        for mode, entry in _warm_attempts(config, entries, near):
            if mode == CONTINUATION:
                raw = _continued(config, request, library, deadline)
                if raw is None:
                    continue
            else:
                try:
                    raw = solve_warm(config, start, goal, entry, mode, deadline, leg)
                except RuntimeError:  # an entry CasADi refuses: the cold path still plans
                    continue
            if raw.stats.success:
                return finish(config, raw, start, goal), raw
            _raise_if_past(deadline, raw)
    cfg, raw = config.plan_method.solve_cold(config, request, deadline)
    return finish(cfg, raw, start, goal), raw


def _raise_if_past(deadline: Deadline, raw: RawSolution) -> None:
    if deadline.passed():
        raise PlanningError(
            ErrorCode.TIMEOUT, "the time budget ran out during the warm starts", raw.stats
        )


def _fallback(config, request: StepRequest, library, kind: str, deadline: Deadline):
    """The plan a caller accepts when the robust one is not ready in time."""
    start, goal, leg = request.start, request.goal, request.leg
    if kind == "library":
        # The stored plans of a gait library (recent.RecentSolutions wraps one).
        library = getattr(library, "library", library)
        if library is None or not library.serves(config):
            return None
        entries = library.nearest(config.method, start, goal, k=1)
        if not entries:
            return None
        plan = library.plan(config.method, entries[0].index)
    else:  # another method's cold solve (methods.PlanMethod.fallbacks)
        cfg = config.with_(method=kind)
        cfg, raw = cfg.plan_method.solve_cold(cfg, request, deadline)
        if not raw.stats.success:
            return None
        plan = extract_plan(cfg, raw, start, goal)
        plan.start_leg = "free" if leg is None else "given"
    plan.fallback = kind
    return plan


def newton_used(config: PlannerConfig) -> bool:
    """Whether warm starts begin with the Newton corrector: on an NLP without
    cost (any feasible point solves it), where config.newton_warm_steps > 0."""
    return config.newton_warm_steps > 0 and not ipopt.problem_for(config).has_cost


def _warm_attempts(config: PlannerConfig, entries: list, near: list = ()) -> list:
    """(mode, entry) in the order tried: the Newton corrector from each of near
    (NLPs without cost; the NEWTON_ENTRIES nearest), the continuation from the
    nearest recent solution (the same NLPs; _continued), then from entries the
    quick L-BFGS attempt from each and exact-Hessian starts from each, nearest
    first. (One request of 200 wide ones failed its L-BFGS attempt from the
    nearest entry; the exact start from there took 59 iterations, 4.3 s, to
    fail, the next entry's converged in 11.)"""
    newton = [(NEWTON, e) for e in near]
    if newton_used(config):
        newton.append((CONTINUATION, None))
    quick = [(WARM_LBFGS, e) for e in entries] if config.quick_warm_used else []
    return newton + quick + [(WARM, e) for e in entries]


def solve_warm(config, start, goal, entry, mode: str = WARM, deadline=None, leg=None):
    """Re-solve from a stored solution: its x, multipliers and control span
    (a RawSolution); with leg, from that leg state (config.fixed_start_leg).
    Mode NEWTON corrects the stored x by Newton steps instead of running IPOPT."""
    params = make_params(config, start, goal, span=entry.span, leg=leg or FREE_LEG)
    if mode == NEWTON:
        return _correct(config, params, entry.x, deadline or Deadline())
    lam = (entry.lam_x, entry.lam_g)
    raw = ipopt.solve(config, params, entry.x, lam=lam, mode=mode, deadline=deadline)
    raw.stats.warm_start = True
    raw.stats.hessian = "lbfgs" if mode == WARM_LBFGS else "exact"
    return raw


def _chord_solve(config, request: StepRequest, library, deadline) -> RawSolution | None:
    """The request's solution by chord steps from a factorised step near it
    (Planner.factorise; the feedback phase of a step prepared a step ahead),
    or None: none kept, config.chord_steps 0, or the steps found no solution
    (the caller's warm starts follow, on what is left of the deadline)."""
    factorised_for = getattr(library, "factorised_for", None)
    if config.chord_steps == 0 or factorised_for is None:
        return None
    start, goal = request.start, request.goal
    near = factorised_for(config, start, goal)
    if near is None:
        return None
    params = make_params(config, start, goal, span=near.span, leg=request.leg or FREE_LEG)
    stop = lambda: deadline.passed() or ipopt.stop_requested()  # noqa: E731
    fix = near.chord.correct(params, config.tol, config.chord_steps, stop=stop)
    if not fix.success:
        return None
    return _corrected(config, params, fix, True, CHORD_SOLVED)


def substeps(key, start, goal) -> int:
    """Equal substeps of at most CONTINUATION_STEP from a solution's (start,
    goal) (key) to start and goal."""
    steps = CONTINUATION_STEP + CONTINUATION_STEP
    far = max(abs(a - b) / lim for a, b, lim in zip(key, (*start, *goal), steps))
    return max(1, math.ceil(far - 1e-9))


def _continued(config, request: StepRequest, library, deadline) -> RawSolution | None:
    """The request's solution by Newton continuation from the nearest recent
    solution or anchor (library: a recent.RecentSolutions), in at most
    CONTINUATION_SUBSTEPS (at least two from one within recent.NEAR: the
    warm starts' Newton correction in one, from the nearest, has just
    failed; without a deadline once more in twice as many where a substep
    fails); or None (an NLP with a cost, nothing kept, too far, or a
    substep not corrected: the IPOPT warm starts and the cold solve follow,
    on what is left of the deadline).
    The warm starts' Newton correction reaches only within recent.NEAR: the
    first step into a new goal and its hold step are often farther."""
    start, goal, leg = request.start, request.goal, request.leg
    kept = getattr(library, "kept", None)
    if kept is None or not newton_used(config):
        return None
    entries = kept(config) + getattr(library, "anchors", lambda c: [])(config)
    if not entries:
        return None
    entry = min(entries, key=lambda e: substeps(e.key, start, goal))  # the latest on a tie
    n = substeps(entry.key, start, goal)
    if library.is_near(entry, start, goal):  # its Newton correction has just failed
        n = max(n, 2)
    if n > CONTINUATION_SUBSTEPS:
        return None
    steps = wall = 0.0
    # A substep not corrected: once more, in halves, where there is no
    # deadline (a step prepared ahead); a request's budget goes to IPOPT then.
    for tries in (n, 2 * n) if deadline.at is None else (n,):
        x, key, target = entry.x, np.asarray(entry.key), np.asarray((*start, *goal))
        for k in range(1, tries + 1):
            s_h, s_v, g_h, g_v = key + (target - key) * k / tries
            start_k, goal_k = (s_h, s_v), (g_h, g_v)
            params = make_params(config, start_k, goal_k, span=entry.span, leg=leg or FREE_LEG)
            raw = _correct(config, params, x, deadline)
            steps, wall = steps + raw.stats.iterations, wall + raw.stats.wall_time
            if not raw.stats.success:
                break
            x = raw.x
        if raw.stats.success:
            stats = raw.stats
            stats.status, stats.iterations, stats.wall_time = CONTINUED, int(steps), wall
            return raw
        if deadline.passed():
            break
    return None


def _correct(config, params, x0, deadline: Deadline) -> RawSolution:
    """The Newton corrector's result as a RawSolution."""
    corrector = ipopt.corrector_for(config)
    fix = corrector.correct(
        x0,
        params,
        config.tol,
        config.newton_warm_steps,
        stop=lambda: deadline.passed() or ipopt.stop_requested(),
    )
    # Stopped by the deadline at a point that meets every constraint as a
    # solve's success asks: a solution all the same (ipopt.FEASIBLE_AT_DEADLINE).
    at_deadline = not fix.success and deadline.passed() and fix.violation < SOLVED_VIOLATION
    status = FEASIBLE_STOP if fix.success else NEWTON_STOPPED
    status = FEASIBLE_AT_DEADLINE if at_deadline else status
    return _corrected(config, params, fix, fix.success or at_deadline, status)


def _corrected(config, params, fix, success: bool, status: str) -> RawSolution:
    """A corrector's result (corrector.Correction) as a RawSolution: an NLP
    without cost, so a feasible point has objective 0 and zero multipliers."""
    stats = SolverStats(
        success=success,
        status=status,
        iterations=fix.steps,
        wall_time=fix.wall_time,
        constraint_violation=fix.violation,
        objective=0.0,
        warm_start=True,
        hessian="none",
    )
    problem = ipopt.problem_for(config)
    lam_x, lam_g = np.zeros(len(fix.x)), np.zeros(problem.nlp["g"].numel())
    return RawSolution(problem, fix.x, np.asarray(params, float), stats, lam_x, lam_g)


def finish(config, raw: RawSolution, start, goal) -> Plan:
    if not raw.stats.success:
        raise solve_failure(raw.stats, "", "solver did not converge")
    ipopt.checkpoint()  # the readout (10-20 ms) cannot pause inside
    return extract_plan(config, raw, start, goal)
