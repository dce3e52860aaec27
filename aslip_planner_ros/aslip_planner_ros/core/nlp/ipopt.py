"""IPOPT plumbing: built NLPs and solvers (SolverCache), one solve, and deadlines.

NLPs are built once per structure (PlannerConfig.structure_key) and reused
with new parameters, since building the robust problem costs far more than
solving it. Solvers are kept per (PlannerConfig.solver_key, mode), Newton
correctors (corrector.py) per structure. All live in a SolverCache, bounded:
the one a planner.Planner owns while its calls run (`using`), else the
process's shared one (plain solver.plan_step calls).
"""

from __future__ import annotations

import contextlib
import contextvars
import itertools
import time
from collections import OrderedDict
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..plan import SolverStats
from ..requests import ErrorCode, PlanningError, failure_code
from .corrector import NewtonCorrector
from .problem import Problem, build_problem, violation
from .spec import NlpConfig
from .threads import one_thread_per_solver

# IPOPT's MUMPS and BLAS read their thread counts when the first solver is
# built; threaded, a 9-case cold solve spun both cores of this machine (CPU
# 3.8 s for 1.95 s of wall time) and took another path (7, 13, 14 iterations
# on three pairs against 7, 12, 7): every process that plans runs one.
one_thread_per_solver()

# Solver modes: a cold start, a warm start with the exact Hessian, and a warm
# start with an L-BFGS Hessian capped at config.quasi_newton_warm_iter iterations.
COLD, WARM, WARM_LBFGS = "cold", "warm", "warm_lbfgs"

# The status of a solve that the iteration callback ended at a feasible
# iterate of an NLP without cost (_StopAtDeadline.feasible_tol).
FEASIBLE_STOP = "Feasible_Point_Found"
# The status of a solve of an NLP without cost that the deadline stopped at an
# iterate meeting every constraint and bound within SOLVED_VIOLATION: a
# solution all the same (the check every solve's success passes), where
# before it was thrown away as a TIMEOUT (one answered "IPOPT stopped after
# 5 iterations (max constraint violation 3.71e-08)" left a robot without a
# plan). Its dynamics defects of at most 1e-6 move the apexes by as much,
# a thousandth of the 1e-3 the plans are held to.
FEASIBLE_AT_DEADLINE = "Feasible_At_Deadline"
SOLVED_VIOLATION = 1e-6

# IPOPT options of a warm start: start from the given primal-dual point and
# keep it interior (push it off the bounds as little as possible).
WARM_OPTIONS = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.warm_start_bound_push": 1e-9,
    "ipopt.warm_start_bound_frac": 1e-9,
    "ipopt.warm_start_slack_bound_push": 1e-9,
    "ipopt.warm_start_slack_bound_frac": 1e-9,
    "ipopt.warm_start_mult_bound_push": 1e-9,
    "ipopt.mu_init": 1e-6,
}

# The L-BFGS warm start of an NLP without cost (Problem.has_cost False): its
# multipliers, and with them the Lagrangian Hessian, are zero at a solution, so
# a constant Hessian (no update history) is the better model; each step is
# then a regularised Newton step on the constraints. MUMPS' scaling (MC64) is
# a tenth of the factorisation time and was not needed on these matrices.
# Wide sample of 100 requests, the 361-point library: the attempt's median
# 48 -> 39 ms, 95th percentile 201 -> 57 ms, at most 11 iterations (25
# before, one of which did not converge). bench/replan_latency.py measures it.
NO_COST_LBFGS_OPTIONS = {
    "ipopt.limited_memory_max_history": 0,
    "ipopt.limited_memory_initialization": "constant",
    "ipopt.limited_memory_init_val": 1e-2,
    "ipopt.mumps_permuting_scaling": 0,
    "ipopt.mumps_scaling": 0,
}


class SolverCache:
    """Built NLPs by structure and IPOPT solvers by (solver key, mode), the
    least recently used dropped beyond max_problems and max_solvers (a
    dropped NLP takes its solvers with it). A robust NLP costs seconds to
    build and tens of MB to keep: the bounds keep a long-running caller that
    changes its settings from growing without end."""

    def __init__(self, max_problems: int = 16, max_solvers: int = 48):
        if max_problems < 1 or max_solvers < 1:
            raise ValueError("a solver cache keeps at least one NLP and one solver")
        self.max_problems, self.max_solvers = max_problems, max_solvers
        self._problems: OrderedDict = OrderedDict()
        self._solvers: OrderedDict = OrderedDict()
        self._correctors: dict = {}  # structure key -> NewtonCorrector

    def problem_for(self, config: NlpConfig) -> Problem:
        key = config.structure_key()
        if key in self._problems:
            self._problems.move_to_end(key)
            return self._problems[key]
        problem = self._problems[key] = build_problem(config)
        while len(self._problems) > self.max_problems:
            old, _ = self._problems.popitem(last=False)
            self._correctors.pop(old, None)
            for skey in [k for k in self._solvers if k[0][: len(old)] == old]:
                del self._solvers[skey]
        return problem

    def solver_for(self, config: NlpConfig, mode: str = COLD):
        """(problem, solver, deadline callback) for this config and mode."""
        problem = self.problem_for(config)
        key = (config.solver_key(), mode)
        if key in self._solvers:
            self._solvers.move_to_end(key)
        else:
            nlp = problem.nlp
            stop = _StopAtDeadline(
                f"stop_{next(_CALLBACK_IDS)}", nlp["x"].numel(), nlp["g"].numel(), nlp["p"].numel()
            )
            opts = {**_options(config, mode, problem.has_cost), "iteration_callback": stop}
            self._solvers[key] = (ca.nlpsol("aslip", "ipopt", problem.nlp, opts), stop)
            while len(self._solvers) > self.max_solvers:
                self._solvers.popitem(last=False)
        solver, stop = self._solvers[key]
        return problem, solver, stop

    def corrector_for(self, config: NlpConfig) -> NewtonCorrector:
        """The Newton corrector of config's NLP (one without cost)."""
        problem = self.problem_for(config)
        key = config.structure_key()
        if key not in self._correctors:
            self._correctors[key] = NewtonCorrector(problem)
        return self._correctors[key]

    def keeps(self, config: NlpConfig) -> bool:
        """Whether some solver of config's solver key is kept."""
        key = config.solver_key()
        return any(k[0] == key for k in self._solvers)

    def sizes(self) -> tuple:
        """(NLPs, solvers) kept."""
        return len(self._problems), len(self._solvers)

    def clear(self) -> None:
        self._problems.clear()
        self._solvers.clear()
        self._correctors.clear()


_CALLBACK_IDS = itertools.count()  # CasADi callbacks need names of their own
_SHARED = SolverCache()  # the process's, for calls outside any Planner
_IN_USE: contextvars.ContextVar = contextvars.ContextVar("solver_cache", default=None)


@contextlib.contextmanager
def using(cache: SolverCache):
    """Every NLP and solver inside the block comes from (and stays in) cache."""
    token = _IN_USE.set(cache)
    try:
        yield cache
    finally:
        _IN_USE.reset(token)


def cache_in_use() -> SolverCache:
    return _IN_USE.get() or _SHARED


class Deadline:
    """A wall-clock instant (time.perf_counter) after which solves stop.

    IPOPT's own max_wall_time is fixed when a solver is built; a deadline is
    per request, so it is checked by an iteration callback instead (IPOPT
    then ends with User_Requested_Stop, reported as TIMEOUT)."""

    def __init__(self, budget_s: float | None = None):
        self.at = None if budget_s is None else time.perf_counter() + float(budget_s)

    def left(self) -> float:
        return float("inf") if self.at is None else self.at - time.perf_counter()

    def passed(self) -> bool:
        return self.left() <= 0.0


class Monitor:
    """Watches the IPOPT solves of one request from outside the solver:
    on_iteration gets each iteration's progress, and stop_requested() = True
    stops the solve in progress (IPOPT then ends with User_Requested_Stop).
    Install one with `monitored`; the default watches nothing."""

    def due(self) -> bool:
        """Whether this iteration's progress is wanted (its violation costs a
        pass over the constraints, so it is computed only then)."""
        return False

    def on_iteration(self, solve: int, iteration: int, objective: float, violation: float):
        pass

    def stop_requested(self) -> bool:
        return False

    def gives_way(self) -> bool:
        """Whether more urgent work waits for the solve to pause (then run at
        its next checkpoint)."""
        return False

    def checkpoint(self) -> None:
        """Run the urgent work that waits (gives_way), here and now. Called
        only where no solver call is in progress on this thread (IPOPT gives
        way by stopping, and its solve runs again after this), so that the
        work may use the very solvers of the job it interrupts."""


_MONITOR: contextvars.ContextVar = contextvars.ContextVar("ipopt_monitor", default=None)
_SOLVES: contextvars.ContextVar = contextvars.ContextVar("ipopt_solves", default=0)


def stop_requested() -> bool:
    """Whether the installed Monitor asks the request's solves to stop, after
    its checkpoint (where a solve asks, it may pause: Monitor.checkpoint;
    callers ask only between solver calls)."""
    monitor = _MONITOR.get()
    if monitor is None:
        return False
    monitor.checkpoint()
    return monitor.stop_requested()


def checkpoint() -> None:
    """The installed Monitor's checkpoint, between the parts of a job that
    cannot pause inside (a factorisation, a readout)."""
    monitor = _MONITOR.get()
    if monitor is not None:
        monitor.checkpoint()


@contextlib.contextmanager
def monitored(monitor: Monitor):
    """Every solve inside the block reports to monitor and stops when it asks."""
    token, count = _MONITOR.set(monitor), _SOLVES.set(0)
    try:
        yield monitor
    finally:
        _MONITOR.reset(token)
        _SOLVES.reset(count)


class _StopAtDeadline(ca.Callback):
    """IPOPT iteration callback: asks IPOPT to stop once the current deadline
    passes or the installed Monitor asks, and reports progress to it."""

    def __init__(self, name: str, nx: int, ng: int, np_: int):
        ca.Callback.__init__(self)
        self.deadline = Deadline()
        self.cap = None  # iterations this solve may take (None: IPOPT's max_iter)
        self.bounds = (np.full(ng, -np.inf), np.full(ng, np.inf))  # (lbg, ubg), set per solve
        self.iteration = 0
        # An NLP without cost is solved at its first iterate that meets every
        # constraint and bound within this (None: IPOPT's own convergence test,
        # which would go on to converge multipliers that carry no information).
        self.feasible_tol = None
        self.x_bounds = (np.full(nx, -np.inf), np.full(nx, np.inf))
        self.feasible = False  # this solve stopped at a feasible iterate
        self.paused = False  # stopped to give way (Monitor.gives_way): run again after
        self._sizes = {"x": nx, "f": 1, "g": ng, "lam_x": nx, "lam_g": ng, "lam_p": np_}
        self.construct(name, {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = self._sizes[ca.nlpsol_out(i)]
        return ca.Sparsity.dense(n, 1)

    def capped(self) -> bool:
        return self.cap is not None and self.iteration >= self.cap

    def eval(self, args):
        monitor = _MONITOR.get()
        if monitor is not None and monitor.due():
            g = np.asarray(args[2]).ravel()
            lbg, ubg = self.bounds
            viol = float(np.max(np.maximum(lbg - g, g - ubg), initial=0.0))
            monitor.on_iteration(_SOLVES.get(), self.iteration, float(args[1]), viol)
        self.iteration += 1
        if self.feasible_tol is not None:
            x, g = np.asarray(args[0]).ravel(), np.asarray(args[2]).ravel()
            if violation(x, g, *self.x_bounds, *self.bounds) <= self.feasible_tol:
                self.feasible = True
                return [1]
        stop = self.deadline.passed() or self.capped()
        if monitor is not None and not stop and monitor.gives_way():
            self.paused = True  # solve() runs the urgent work, then this solve again
            return [1]
        return [1 if stop or (monitor is not None and monitor.stop_requested()) else 0]


def problem_for(config: NlpConfig) -> Problem:
    """The built NLP of config's structure, from the cache in use."""
    return cache_in_use().problem_for(config)


def _options(config: NlpConfig, mode: str, has_cost: bool = True) -> dict:
    opts = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.tol": config.tol,
        "ipopt.constr_viol_tol": config.tol,
        "ipopt.max_iter": config.max_iter,
        "ipopt.max_wall_time": config.max_wall_time,
    }
    if mode != COLD:
        opts.update(WARM_OPTIONS)
    opts.update(config.plan_method.ipopt_options(config, mode))
    if mode == WARM_LBFGS:
        opts["ipopt.hessian_approximation"] = "limited-memory"
        opts["ipopt.max_iter"] = config.quasi_newton_warm_iter
        if not has_cost:
            opts.update(NO_COST_LBFGS_OPTIONS)
    return opts


def corrector_for(config: NlpConfig) -> NewtonCorrector:
    """The Newton corrector of config's NLP, from the cache in use."""
    return cache_in_use().corrector_for(config)


def solver_for(config: NlpConfig, mode: str = COLD):
    """(problem, solver, deadline callback) for this config and mode, from
    the cache in use."""
    return cache_in_use().solver_for(config, mode)


@dataclass
class RawSolution:
    problem: Problem
    x: np.ndarray
    params: np.ndarray
    stats: SolverStats
    lam_x: np.ndarray
    lam_g: np.ndarray


def solve(config, params, x0, lam=None, mode=None, deadline: Deadline | None = None, cap=None):
    """One IPOPT solve; with multipliers lam = (lam_x, lam_g) it is a warm
    start. cap: stop after this many iterations (status
    Maximum_Iterations_Exceeded), with the same solver object."""
    mode = mode or (COLD if lam is None else WARM)
    problem, solver, stop = solver_for(config, mode)
    bnd = problem.bounds
    feasible_stop = config.stop_when_feasible and not problem.has_cost
    _SOLVES.set(_SOLVES.get() + 1)
    deadline = deadline or Deadline()
    args = dict(x0=x0, p=params, **bnd)
    if lam is not None:
        args.update(lam_x0=lam[0], lam_g0=lam[1])
    while True:
        # Set per run: urgent work run at a pause may solve with this solver.
        stop.deadline, stop.cap = deadline, cap
        stop.bounds, stop.iteration = (bnd["lbg"], bnd["ubg"]), 0
        stop.x_bounds, stop.feasible, stop.paused = (bnd["lbx"], bnd["ubx"]), False, False
        stop.feasible_tol = config.tol if feasible_stop else None
        t0 = time.perf_counter()
        sol = solver(**args)
        wall = time.perf_counter() - t0
        st = solver.stats()
        if not stop.paused:
            break
        # Paused to give way: the urgent work runs, then this solve runs again
        # from its own start, so that its result is the one it would have had
        # (resumed from its iterate, IPOPT would start its barrier parameter
        # and filter again there, on another path).
        checkpoint()
    x = np.asarray(sol["x"]).ravel()
    g = np.asarray(sol["g"]).ravel()
    viol = violation(x, g, bnd["lbx"], bnd["ubx"], bnd["lbg"], bnd["ubg"])
    success = bool(st.get("success", False)) and viol < SOLVED_VIOLATION
    status = st.get("return_status", "unknown")
    if status == "User_Requested_Stop" and stop.feasible:
        # Stopped by the callback at a feasible iterate of an NLP without cost:
        # a solution, as checked again here on what IPOPT returned.
        status, success = FEASIBLE_STOP, viol <= config.tol
    elif status == "User_Requested_Stop" and stop.deadline.passed() and feasible_stop:
        if viol < SOLVED_VIOLATION:  # a solution at hand when the time ran out
            status, success = FEASIBLE_AT_DEADLINE, True
    elif status == "User_Requested_Stop" and stop.capped() and not stop.deadline.passed():
        status = "Maximum_Iterations_Exceeded"  # the cap, not the deadline or a cancel
    stats = SolverStats(
        success=success,
        status=status,
        iterations=int(st.get("iter_count", -1)),
        wall_time=wall,
        constraint_violation=viol,
        objective=float(sol["f"]),
    )
    lam_x = np.asarray(sol["lam_x"]).ravel()
    lam_g = np.asarray(sol["lam_g"]).ravel()
    return RawSolution(problem, x, np.asarray(params, float), stats, lam_x, lam_g)


def solve_failure(st: SolverStats, during: str, what: str) -> PlanningError:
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
