"""Solve strategy: seeds, retries, warm starts, deadlines and fallbacks.

The other jobs live in their own modules: request checks and error codes in
`requests` (no CasADi), IPOPT plumbing and caches in `ipopt`, the plan
read-out in `readout`. This module is the planner's entry point.
"""

from __future__ import annotations

import numpy as np

from . import gait, ipopt
from .config import FALLBACKS, METHODS, PlannerConfig, own_touchdowns, touchdown_twin
from .ipopt import WARM, WARM_LBFGS, Deadline, RawSolution
from .model import FREE_LEG
from .plan import Plan
from .problem import PHASES
from .readout import extract_plan, nominal_accel
from .requests import ErrorCode, PlanningError, RequestLimits, check_apex, check_leg, failure_code
from .seed import passive_seed

__all__ = [
    "ErrorCode",
    "PlanningError",
    "RequestLimits",
    "check_apex",
    "plan_step",
    "plan_step_raw",
    "prepare",
]

# Control spans tried, in order, when the configured cold solve does not
# converge: the span fixes where the shared control points sit.
RETRY_SPAN_MARGINS = (1.5, 1.1)

# Time kept back from a request's budget for its fallback plan and read-out [s]:
# a minimum-effort solve takes 25-65 ms here (the wide sample's large changes).
FALLBACK_RESERVE_S = 0.1
# The fallback is stopped no earlier than this after the robust attempt [s]: a
# plan somewhat late beats none (the budget's end alone cut off slow ones).
FALLBACK_MIN_S = 0.5


def make_params(config, start, goal, span=1.0, leg=FREE_LEG) -> np.ndarray:
    return ipopt.problem_for(config).params(start, goal, span=span, leg=leg)


def solve_min_effort(config, start, goal, leg=None, x0=None, deadline=None) -> RawSolution:
    """Minimum-effort step; from a given leg state if leg is set; x0 seeds it
    (any minimum-effort solution has the same variable layout)."""
    cfg = config.with_(method="min_effort", fixed_start_leg=leg is not None)
    problem = ipopt.problem_for(cfg)
    if x0 is None:
        seed = passive_seed(cfg.model, start, goal, cfg.nodes)
        x0 = problem.fill_case(problem.zeros(), 0, seed)
    params = problem.params(start, goal, leg=leg or FREE_LEG)
    return ipopt.solve(cfg, params, x0, deadline=deadline)


def robust_seed(config: PlannerConfig, start, goal, deadline=None, leg=None):
    """(x0, params) of a cold robust solve: each case seeded with its own
    minimum-effort solution from the nominal leg state (the given one, or the
    nominal step's free choice)."""
    nominal = solve_min_effort(config, start, goal, leg=leg, deadline=deadline)
    if not nominal.stats.success:
        # Without the nominal step there is no seed, and usually no robust plan.
        raise solve_failure(
            nominal.stats,
            "while seeding the robust solve",
            "the nominal step alone did not converge",
        )
    problem = ipopt.problem_for(config)
    x0 = problem.zeros()
    nom_case = nominal.problem.read_case(nominal.x, 0)
    nominal_leg = tuple(nom_case["descent"]["setpoint"][:, 0])  # the given one, if given
    durations = []
    rigid_seeds = {(0.0, 0.0): nom_case}  # by (drop, speed error): one solve each
    for c, spec in enumerate(config.cases):
        key = (spec.drop, spec.speed_error)
        if key not in rigid_seeds:
            case_start = (start[0] + spec.drop, start[1] + spec.speed_error)
            seed = solve_min_effort(config, case_start, goal, nominal_leg, nominal.x, deadline)
            ok = seed.stats.success
            rigid_seeds[key] = seed.problem.read_case(seed.x, 0) if ok else nom_case
        case = rigid_seeds[key]
        if spec.compliant:
            case = _soft_ground_seed(config, spec, case)
        problem.fill_case(x0, c, case)
        durations.append(sum(case[n]["duration"] for n in PHASES))
    span = config.span_margin * max(durations)
    knots = np.linspace(0.0, span, config.control_points)
    problem.pack(x0, "ctrl_accel", np.interp(knots, *nominal_accel(nom_case))[:, None])
    problem.pack(x0, "ctrl_r0_0", nominal_leg[0])
    problem.pack(x0, "ctrl_dr0_0", nominal_leg[1])
    return x0, problem.params(start, goal, span=span, leg=leg or FREE_LEG)


def _soft_ground_seed(config: PlannerConfig, spec, case: dict) -> dict:
    """A rigid-ground case seed for a compliant-ground case: the same body
    motion, the ground deflected as a static spring under the rigid step's
    vertical force (the NLP then finds the compliant motion)."""
    stance = dict(case["stance"])
    body, sp = stance["body"], stance["setpoint"]
    force, r = gait.stance_force(config.model, body, sp)
    d = np.maximum(force, 0.0) * body[1] / r / spec.ground_stiffness
    stance["deflection"] = d[None, :]
    return {**case, "stance": stance}


def staged_seed(config: PlannerConfig, start, goal, deadline=None, leg=None):
    """(x0, params) for a problem whose cases share touchdowns, from the robust
    plan of its own-touchdown cases alone (a problem without slacks, solved
    as fast as the height cases): each sharing case starts from its twin's
    solution (soft ground deflected statically), the profile from the shared
    one. On 6 wide pairs (height+impedance) this cut the slowest cold solve
    from 16.6 s to 3.8 s and the median from 2.9 s to 2.4 s. None when the
    inner plan does not solve (the caller then seeds case by case)."""
    own = own_touchdowns(config.cases)
    inner = config.with_(disturbances=tuple(config.cases[i] for i in own[1:]))
    raw = solve_robust_cold(inner, start, goal, deadline, leg)
    if not raw.stats.success:
        return None
    problem = ipopt.problem_for(config)
    x0 = problem.zeros()
    for c, spec in enumerate(config.cases):
        case = raw.problem.read_case(raw.x, own.index(touchdown_twin(config.cases, c)))
        if spec.compliant:
            case = _soft_ground_seed(config, spec, case)
        problem.fill_case(x0, c, case)
    for name in ("ctrl_accel", "ctrl_r0_0", "ctrl_dr0_0"):
        problem.pack(x0, name, raw.problem.unpack(raw.x, name))
    span = raw.problem.param(raw.params, "span")
    return x0, problem.params(start, goal, span=span, leg=leg or FREE_LEG)


def solve_robust_cold(config: PlannerConfig, start, goal, deadline=None, leg=None) -> RawSolution:
    seed = None
    if len(own_touchdowns(config.cases)) < len(config.cases):
        seed = staged_seed(config, start, goal, deadline, leg)
    x0, params = seed or robust_seed(config, start, goal, deadline, leg)
    raw = ipopt.solve(config, params, x0, deadline=deadline)
    raw.stats.hessian = config.cold_hessian_used
    return raw


def prepare(config: PlannerConfig, library=None, leg_states=False, warm=False) -> None:
    """Build every NLP and IPOPT solver a request may need, so that none pays
    for it (building the robust solvers takes seconds): the cold path's (which
    includes the minimum-effort fallback's), by planning one step, and the warm
    modes' when the library serves config or warm is set (warm starts from
    recent solutions, recent.RecentSolutions); with leg_states, the same again
    for requests that give the start leg state (their constraints differ)."""
    for leg in (None, FREE_LEG) if leg_states else (None,):
        try:
            plan_step(config, (1.1, 1.0), (1.1, 1.0), leg=leg)
        except PlanningError:
            pass  # the solvers are built whether or not this step converges
        cfg = config.with_(fixed_start_leg=leg is not None)
        if warm or (library is not None and library.serves(cfg)):
            for mode in (WARM_LBFGS, WARM) if cfg.quick_warm_used else (WARM,):
                ipopt.solver_for(cfg, mode)


def check_library(config: PlannerConfig, library) -> None:
    """LibraryError unless the library's entries, for each method whose NLP
    it serves, have that NLP's numbers of variables and constraints."""
    for method in METHODS:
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
    try:
        config.validate()
    except ValueError as exc:
        raise PlanningError(ErrorCode.INVALID_PARAMETERS, str(exc)) from None
    _check_budget(budget_s, fallback)
    start, goal = check_apex("start", start), check_apex("goal", goal)
    if leg is not None:
        leg = check_leg(leg, config.model)
    robust = config.method == "robust"
    reserve = FALLBACK_RESERVE_S if robust and fallback != "none" else 0.0
    final = Deadline(budget_s)
    deadline = Deadline(None if budget_s is None else budget_s - reserve)
    try:
        return _solve_from_leg(config, start, goal, library, deadline, leg, leg_reset)
    except PlanningError as exc:
        if robust and exc.code == ErrorCode.TIMEOUT and fallback != "none":
            left = Deadline(max(final.left(), FALLBACK_MIN_S))
            cfg = config.with_(fixed_start_leg=leg is not None)
            exc.fallback = _fallback(cfg, start, goal, library, fallback, left, leg)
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


def _solve_from_leg(config, start, goal, library, deadline, leg, leg_reset=True):
    """_solve from the given leg state; when no plan starts from it (after a
    large apex error, say), from a free leg, flagged, rather than no plan."""
    if leg is None:
        return _solve(config.with_(fixed_start_leg=False), start, goal, library, deadline)
    try:
        plan, raw = _solve(config.with_(fixed_start_leg=True), start, goal, library, deadline, leg)
    except PlanningError as exc:
        if not leg_reset or exc.code not in LEG_RESET_CODES or deadline.passed():
            raise
        free = config.with_(fixed_start_leg=False)
        plan, raw = _solve(free, start, goal, library, deadline)
        plan.start_leg = "reset"
        return plan, raw
    plan.start_leg = "given"
    return plan, raw


def _solve(config, start, goal, library, deadline, leg=None):
    if library is not None and library.serves(config):
        entries = library.nearest(config.method, start, goal, config=config)
        for mode, entry in _warm_attempts(config, entries):
            try:
                raw = solve_warm(config, start, goal, entry, mode, deadline, leg)
            except RuntimeError:  # an entry CasADi refuses: the cold path still plans
                continue
            if raw.stats.success:
                return finish(config, raw, start, goal), raw
            _raise_if_past(deadline, raw)
    if config.method == "min_effort":
        raw = solve_min_effort(config, start, goal, leg=leg, deadline=deadline)
        return finish(config, raw, start, goal), raw
    return _robust_cold_with_retries(config, start, goal, deadline, leg)


def _raise_if_past(deadline: Deadline, raw: RawSolution) -> None:
    if deadline.passed():
        raise PlanningError(
            ErrorCode.TIMEOUT, "the time budget ran out during the warm starts", raw.stats
        )


def _robust_cold_with_retries(config: PlannerConfig, start, goal, deadline: Deadline, leg=None):
    margins = [config.span_margin, *(m for m in RETRY_SPAN_MARGINS if m != config.span_margin)]
    for margin in margins:
        cfg = config.with_(span_margin=margin)
        raw = solve_robust_cold(cfg, start, goal, deadline, leg)
        if raw.stats.success or failure_code(raw.stats.status) == ErrorCode.TIMEOUT:
            break
    return finish(cfg, raw, start, goal), raw


def _fallback(config, start, goal, library, kind: str, deadline: Deadline, leg=None):
    """The plan a caller accepts when the robust one is not ready in time."""
    if kind == "library":
        # The stored plans of a gait library (recent.RecentSolutions wraps one).
        library = getattr(library, "library", library)
        if library is None or not library.serves(config):
            return None
        entries = library.nearest(config.method, start, goal, k=1)
        if not entries:
            return None
        plan = library.plan(config.method, entries[0].index)
    else:
        cfg = config.with_(method="min_effort")
        raw = solve_min_effort(cfg, start, goal, leg=leg, deadline=deadline)
        if not raw.stats.success:
            return None
        plan = extract_plan(cfg, raw, start, goal)
        plan.start_leg = "free" if leg is None else "given"
    plan.fallback = kind
    return plan


def _warm_attempts(config: PlannerConfig, entries: list) -> list:
    """(mode, entry) in the order tried: the quick L-BFGS attempt from the
    nearest entry, then exact-Hessian starts from each entry."""
    first = [(WARM_LBFGS, entries[0])] if config.quick_warm_used and entries else []
    return first + [(WARM, e) for e in entries]


def solve_warm(config, start, goal, entry, mode: str = WARM, deadline=None, leg=None):
    """Re-solve from a stored solution: its x, multipliers and control span
    (a RawSolution); with leg, from that leg state (config.fixed_start_leg)."""
    params = make_params(config, start, goal, span=entry.span, leg=leg or FREE_LEG)
    lam = (entry.lam_x, entry.lam_g)
    raw = ipopt.solve(config, params, entry.x, lam=lam, mode=mode, deadline=deadline)
    raw.stats.warm_start = True
    raw.stats.hessian = "lbfgs" if mode == WARM_LBFGS else "exact"
    return raw


def finish(config, raw: RawSolution, start, goal) -> Plan:
    if not raw.stats.success:
        raise solve_failure(raw.stats, "", "solver did not converge")
    return extract_plan(config, raw, start, goal)


def solve_failure(st, during: str, what: str) -> PlanningError:
    """The PlanningError of an IPOPT run that did not succeed (stats st): TIMEOUT
    when the deadline stopped it (during: where, e.g. "while seeding"), else the
    status's code, with what went wrong (what) and how far it got."""
    where = (
        f"after {st.iterations} iterations (max constraint violation {st.constraint_violation:.2e})"
    )
    if st.status == "User_Requested_Stop":
        if during:
            return PlanningError(ErrorCode.TIMEOUT, f"the time budget ran out {during}", st)
        return PlanningError(
            ErrorCode.TIMEOUT, f"the time budget ran out: IPOPT stopped {where}", st
        )
    return PlanningError(failure_code(st.status), f"{what}: {st.status} {where}", st)
