"""Solving: request checks, initial guesses, IPOPT, and reading out a Plan.

NLPs are built once per structure (PlannerConfig.structure_key) and reused
with new parameters, since building the robust problem costs far more than
solving it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import model as mdl
from .config import PlannerConfig
from .plan import CaseTrajectory, Plan, SetpointProfile, SolverStats, TouchdownSchedule
from .problem import PHASES, Problem, build_problem
from .seed import passive_seed
from .setpoint import interpolant, piecewise_linear_accel


class PlanningError(Exception):
    """A request the planner cannot turn into a plan. code is a short word."""

    def __init__(self, code: str, message: str, stats: SolverStats | None = None):
        super().__init__(message)
        self.code = code
        self.stats = stats


@dataclass(frozen=True)
class RequestLimits:
    """Apex states the planner accepts [l0, sqrt(g l0)]."""

    height: tuple = (0.75, 2.0)
    speed: tuple = (0.0, 3.0)


def check_apex(name: str, apex, limits: RequestLimits = RequestLimits()) -> tuple:
    try:
        h, v = (float(apex[0]), float(apex[1]))
    except (TypeError, ValueError, IndexError):
        raise PlanningError(
            "INVALID_INPUT", f"{name} must be (height, speed), got {apex!r}"
        ) from None
    if not (math.isfinite(h) and math.isfinite(v)):
        raise PlanningError("INVALID_INPUT", f"{name} has a non-finite value: ({h}, {v})")
    lo, hi = limits.height
    if h < lo:
        raise PlanningError(
            "INVALID_INPUT", f"{name} apex height {h:g} is too low for the leg (minimum {lo:g})"
        )
    if h > hi:
        raise PlanningError("INVALID_INPUT", f"{name} apex height {h:g} is above {hi:g}")
    lo, hi = limits.speed
    if not lo <= v <= hi:
        raise PlanningError(
            "INVALID_INPUT", f"{name} forward speed {v:g} is outside [{lo:g}, {hi:g}]"
        )
    return h, v


_PROBLEMS: dict = {}  # built NLPs by structure
_CACHE: dict = {}  # IPOPT solvers by (solver key, mode)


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


# Solver modes: a cold start, a warm start with the exact Hessian, and a warm
# start with an L-BFGS Hessian capped at config.quasi_newton_warm_iter iterations.
COLD, WARM, WARM_LBFGS = "cold", "warm", "warm_lbfgs"


def _solver_options(config: PlannerConfig, mode: str) -> dict:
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
    if mode == WARM_LBFGS:
        opts["ipopt.hessian_approximation"] = "limited-memory"
        opts["ipopt.max_iter"] = config.quasi_newton_warm_iter
    return opts


def _solver_for(config: PlannerConfig, mode: str = COLD):
    key = config.structure_key()
    if key not in _PROBLEMS:
        _PROBLEMS[key] = build_problem(config)
    problem = _PROBLEMS[key]
    key = config.solver_key()
    if (key, mode) not in _CACHE:
        opts = _solver_options(config, mode)
        _CACHE[key, mode] = ca.nlpsol("aslip", "ipopt", problem.nlp, opts)
    return problem, _CACHE[key, mode]


@dataclass
class RawSolution:
    problem: Problem
    x: np.ndarray
    params: np.ndarray
    stats: SolverStats
    lam_x: np.ndarray
    lam_g: np.ndarray


def solve_raw(config, params, x0, lam=None, mode=None) -> RawSolution:
    """One IPOPT solve; with multipliers lam = (lam_x, lam_g) it is a warm start."""
    mode = mode or (COLD if lam is None else WARM)
    problem, solver = _solver_for(config, mode)
    bnd = problem.bounds
    args = dict(x0=x0, p=params, **bnd)
    if lam is not None:
        args.update(lam_x0=lam[0], lam_g0=lam[1])
    t0 = time.perf_counter()
    sol = solver(**args)
    wall = time.perf_counter() - t0
    st = solver.stats()
    x = np.asarray(sol["x"]).ravel()
    g = np.asarray(sol["g"]).ravel()
    viol = max(
        float(np.max(np.maximum(bnd["lbg"] - g, 0), initial=0)),
        float(np.max(np.maximum(g - bnd["ubg"], 0), initial=0)),
        float(np.max(np.maximum(bnd["lbx"] - x, 0), initial=0)),
        float(np.max(np.maximum(x - bnd["ubx"], 0), initial=0)),
    )
    status = st.get("return_status", "unknown")
    success = bool(st.get("success", False)) and viol < 1e-6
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


def make_params(config, start, goal, span=1.0, leg=(0.95, 0.0)) -> np.ndarray:
    offsets = list(config.cases[1:])
    return np.array([start[0], start[1], goal[0], goal[1], span, leg[0], leg[1], *offsets])


def _min_effort_seed(config: PlannerConfig, start, goal) -> np.ndarray:
    problem, _ = _solver_for(config)
    seed = passive_seed(config.model, start, goal, config.nodes)
    x0 = np.zeros(problem.builder._nx)
    return fill_case(problem, x0, 0, seed)


def fill_case(problem: Problem, x0: np.ndarray, c: int, seed: dict) -> np.ndarray:
    """Copy a case seed (per-phase arrays) into a decision vector."""
    b = problem.builder
    b.pack(x0, f"c{c}_theta", seed["theta"])
    for name in PHASES:
        ph = seed[name]
        for key in ("body", "setpoint", "accel", "duration"):
            b.pack(x0, f"c{c}_{name}_{key}", ph[key])
        sp = np.asarray(ph["setpoint"])
        for j in range(sp.shape[1] - 1):
            mid = f"c{c}_{name}_mid{j}"
            if mid in b.index:
                b.pack(x0, mid, ((sp[:, j] + sp[:, j + 1]) / 2)[:, None])
    return x0


def read_case(problem: Problem, x: np.ndarray, c: int) -> dict:
    b = problem.builder
    out = {"theta": float(b.unpack(x, f"c{c}_theta")[0, 0])}
    for name in PHASES:
        out[name] = {
            key: b.unpack(x, f"c{c}_{name}_{key}")
            for key in ("body", "setpoint", "accel", "duration")
        }
        out[name]["duration"] = float(out[name]["duration"][0, 0])
    return out


def solve_min_effort(config, start, goal, leg=None, x0=None) -> RawSolution:
    """Minimum-effort step; from a given leg state if leg is set; x0 seeds it
    (any minimum-effort solution has the same variable layout)."""
    cfg = config.with_(method="min_effort", fixed_start_leg=leg is not None)
    if x0 is None:
        x0 = _min_effort_seed(cfg, start, goal)
    params = make_params(cfg, start, goal, leg=leg or (0.95, 0.0))
    return solve_raw(cfg, params, x0)


def solve_robust_cold(config: PlannerConfig, start, goal) -> RawSolution:
    nominal = solve_min_effort(config, start, goal)
    if not nominal.stats.success:
        # Without the nominal step there is no seed, and usually no robust plan.
        st = nominal.stats
        raise PlanningError(
            failure_code(st.status),
            f"the nominal step alone did not converge: {st.status} after {st.iterations} "
            f"iterations (max constraint violation {st.constraint_violation:.2e})",
            st,
        )
    problem, _ = _solver_for(config)
    x0 = np.zeros(problem.builder._nx)
    nom_case = read_case(nominal.problem, nominal.x, 0)
    leg = tuple(nom_case["descent"]["setpoint"][:, 0])
    durations = []
    for c, offset in enumerate(config.cases):
        if c == 0:
            case = nom_case
        else:
            seed = solve_min_effort(
                config, (start[0] - offset, start[1]), goal, leg=leg, x0=nominal.x
            )
            case = read_case(seed.problem, seed.x, 0) if seed.stats.success else nom_case
        fill_case(problem, x0, c, case)
        durations.append(sum(case[n]["duration"] for n in PHASES))
    span = config.span_margin * max(durations)
    knots = np.linspace(0.0, span, config.control_points)
    accel = nominal_accel(nom_case)
    b = problem.builder
    b.pack(x0, "ctrl_accel", np.interp(knots, *accel)[:, None])
    b.pack(x0, "ctrl_r0_0", leg[0])
    b.pack(x0, "ctrl_dr0_0", leg[1])
    params = make_params(config, start, goal, span=span)
    return solve_raw(config, params, x0)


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


def prepare(config: PlannerConfig, library=None) -> None:
    """Build every NLP and IPOPT solver a request may need, so that none pays
    for it (building the robust solvers takes seconds): the cold path's, by
    planning one step, and the warm modes' when the library serves config."""
    try:
        plan_step(config, (1.1, 1.0), (1.1, 1.0))
    except PlanningError:
        pass  # the solvers are built whether or not this step converges
    if library is not None and library.serves(config):
        for mode in (WARM_LBFGS, WARM) if _quick_warm(config) else (WARM,):
            _solver_for(config, mode)


def plan_step(config: PlannerConfig, start, goal, library=None) -> Plan:
    """Plan one step from an apex to the next. Raises PlanningError.

    With a GaitLibrary built for the same configuration, the solve starts from
    the nearest library solutions (primal and dual); if none of those
    converges it falls back to the cold path, so a library never loses a plan.
    """
    return plan_step_raw(config, start, goal, library)[0]


def plan_step_raw(config: PlannerConfig, start, goal, library=None):
    try:
        config.validate()
    except ValueError as exc:
        raise PlanningError("INVALID_CONFIG", str(exc)) from None
    start = check_apex("start", start)
    goal = check_apex("goal", goal)
    if library is not None and library.serves(config):
        for mode, entry in _warm_attempts(config, library.nearest(config.method, start, goal)):
            raw = solve_warm(config, start, goal, entry, mode)
            if raw.stats.success:
                return finish(config, raw, start, goal), raw
    if config.method == "min_effort":
        raw = solve_min_effort(config, start, goal)
        return finish(config, raw, start, goal), raw
    return _robust_cold_with_retries(config, start, goal)


# Control spans tried, in order, when the configured one does not converge: the
# span fixes where the shared control points sit, and a converging span was
# found for every failure of the default one that was looked at.
RETRY_SPAN_MARGINS = (1.5, 1.1)


def _robust_cold_with_retries(config: PlannerConfig, start, goal):
    margins = [config.span_margin, *(m for m in RETRY_SPAN_MARGINS if m != config.span_margin)]
    for margin in margins:
        cfg = config.with_(span_margin=margin)
        raw = solve_robust_cold(cfg, start, goal)
        if raw.stats.success or failure_code(raw.stats.status) == "TIMEOUT":
            break
    return finish(cfg, raw, start, goal), raw


def _quick_warm(config: PlannerConfig) -> bool:
    """Whether warm starts begin with the L-BFGS attempt (robust only, see PlannerConfig)."""
    return config.method == "robust" and config.quasi_newton_warm_iter > 0


def _warm_attempts(config: PlannerConfig, entries: list) -> list:
    """(mode, entry) in the order tried: the quick L-BFGS attempt from the
    nearest entry, then exact-Hessian starts from each entry."""
    first = [(WARM_LBFGS, entries[0])] if _quick_warm(config) and entries else []
    return first + [(WARM, e) for e in entries]


def solve_warm(config: PlannerConfig, start, goal, entry, mode: str = WARM) -> RawSolution:
    """Re-solve from a stored solution: its x, multipliers and control span."""
    params = make_params(config, start, goal, span=entry.span)
    raw = solve_raw(config, params, entry.x, lam=(entry.lam_x, entry.lam_g), mode=mode)
    raw.stats.warm_start = True
    raw.stats.hessian = "lbfgs" if mode == WARM_LBFGS else "exact"
    return raw


def finish(config, raw: RawSolution, start, goal) -> Plan:
    if not raw.stats.success:
        code = failure_code(raw.stats.status)
        raise PlanningError(
            code,
            f"solver did not converge: {raw.stats.status} after {raw.stats.iterations} "
            f"iterations (max constraint violation {raw.stats.constraint_violation:.2e})",
            raw.stats,
        )
    return extract_plan(config, raw, start, goal)


def failure_code(status: str) -> str:
    if "Time_Exceeded" in status:
        return "TIMEOUT"
    if "Infeasible" in status or "Restoration_Failed" in status:
        return "INFEASIBLE"
    return "NOT_CONVERGED"


def extract_plan(config: PlannerConfig, raw: RawSolution, start, goal) -> Plan:
    problem, x = raw.problem, raw.x
    cases = [read_case(problem, x, c) for c in range(problem.n_cases)]
    trajectories = [
        _trajectory(config.model, offset, case) for offset, case in zip(config.cases, cases)
    ]
    if problem.config.method == "robust":
        setpoint, residual = _robust_setpoint(problem, raw, trajectories)
        raw.stats.linking_residual = residual
        pts = sorted((t.t_touchdown, t.theta) for t in trajectories)
        # Cases are few (5 by default): monotone cubic interpolation between them
        # leaves 10x smaller apex errors at the disturbances in between than linear.
        touchdown = TouchdownSchedule([p[0] for p in pts], [p[1] for p in pts], "pchip")
    else:
        nom = trajectories[0]
        t, a = nominal_accel(cases[0])
        acc = piecewise_linear_accel(t, a)
        setpoint = _profile_from_ppoly(acc, nom.r0[0], nom.dr0[0])
        touchdown = fixed_foot_schedule(nom, setpoint, start[1])
    return Plan(
        method=problem.config.method,
        start=tuple(start),
        goal=tuple(goal),
        setpoint=setpoint,
        touchdown=touchdown,
        cases=trajectories,
        solver=raw.stats,
        config=config.to_dict(),
    )


def _profile_from_ppoly(acc, r0_start, dr0_start) -> SetpointProfile:
    return SetpointProfile(
        breaks=[float(v) for v in acc.x],
        accel_coeffs=np.asarray(acc.c).tolist(),
        r0_start=float(r0_start),
        dr0_start=float(dr0_start),
    )


def _robust_setpoint(problem: Problem, raw: RawSolution, trajectories):
    b = problem.builder
    values = b.unpack(raw.x, "ctrl_accel").ravel()
    r0_0 = float(b.unpack(raw.x, "ctrl_r0_0")[0, 0])
    dr0_0 = float(b.unpack(raw.x, "ctrl_dr0_0")[0, 0])
    span = float(raw.params[4])
    knots = np.linspace(0.0, span, len(values))
    acc = interpolant(knots, values, problem.config.linking)
    setpoint = _profile_from_ppoly(acc, r0_0, dr0_0)
    # How far each node's input and set point sit from the shared profile.
    residual = 0.0
    for tr in trajectories:
        r, v, a = setpoint.evaluate(np.asarray(tr.time))
        for got, want in ((tr.accel, a), (tr.r0, r), (tr.dr0, v)):
            residual = max(residual, float(np.max(np.abs(np.asarray(got) - want))))
    return setpoint, residual


def fixed_foot_schedule(nom: CaseTrajectory, setpoint: SetpointProfile, speed, n=120):
    """The paper's policy for the minimum-effort plan: the leg points at a fixed
    horizontal touchdown location. In descending flight x = V t whatever the
    ground height, so the policy is a function of time alone."""
    foot_x = nom.x[_touchdown_index(nom)] + nom.r0[_touchdown_index(nom)] * math.sin(nom.theta)
    t_max = max(2.0 * nom.t_touchdown, nom.t_touchdown + 0.5)
    times = np.unique(np.concatenate([np.linspace(0.0, t_max, n), [nom.t_touchdown]]))
    r0, _, _ = setpoint.evaluate(times)
    s = np.clip((foot_x - speed * times) / r0, -0.99, 0.99)
    return TouchdownSchedule(times.tolist(), np.arcsin(s).tolist(), "linear")


def _touchdown_index(tr: CaseTrajectory) -> int:
    return tr.phase.index(1) - 1


def _trajectory(p, offset, case) -> CaseTrajectory:
    cols = {k: [] for k in ("time", "phase", "x", "y", "vx", "vy", "r0", "dr0", "accel", "force")}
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
        force = (
            mdl.leg_force(p, body[0], body[1], body[2], body[3], sp[0], sp[1])
            if name == "stance"
            else np.zeros(n)
        )
        for key, val in zip(
            ("time", "x", "y", "vx", "vy", "r0", "dr0", "accel", "force"),
            (t, xs, body[1], body[2], body[3], sp[0], sp[1], acc[0], force),
        ):
            cols[key].extend(float(v) for v in val)
        cols["phase"].extend([i] * n)
        t0 += ph["duration"]
    d, s = case["descent"]["duration"], case["stance"]["duration"]
    return CaseTrajectory(
        offset=float(offset),
        theta=case["theta"],
        t_touchdown=d,
        t_liftoff=d + s,
        duration=t0,
        **cols,
    )
