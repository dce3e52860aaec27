"""Direct-collocation NLP for one apex-to-apex step (variables, constraints, costs).

One *case* is a copy of the three-phase step (descending flight, stance,
ascending flight) in the world of its disturbance spec (cases.CaseSpec: a
value per parameter of each disturbance kind, disturbances/). The minimum-effort problem has
the nominal case only; the robust problem has the nominal case plus the
disturbance cases, all sharing one set-point profile in absolute time.

Per phase and node the variables are the body state (x, y, vx, vy) and the set
point (r0, r0'); the minimum-effort problem also has the acceleration u = r0''
at each node. In the robust problem the acceleration is the shared profile
itself (no per-node copy: linking one would add a constraint that is only C0 in
the node time, kinked at every control point). Each case's frame has its own
ground at y = 0, so case c starts where its kinds put it (CaseSpec.start_in_frame:
height H0 - offset_c + height_error_c, speed V0 + speed_error_c for today's)
and must reach the goal apex (H1 above the ground it ran on, V1).

Compliant ground (model.Ground, model.compliant_stance): the case's stance
carries the contact point's deflection d as a fifth collocated state, zero at
touchdown; rigid cases are built exactly as without compliance. Cases of equal
drop (CaseSpec.drop) touch down at one time, so they share one leg angle (the
touchdown schedule is a function of time).

What differs between the plan methods (how the input enters: per-node
accelerations or one shared profile, their cost and limits) is the method's
NlpInput (methods/); what differs between case kinds is read from the
CaseSpec (cases.py). This module builds what every NLP has: the phases, the
dynamics, guards, gait limits and apex conditions of each case.

NLP parameters: PARAMS (start, goal, control span, given leg state), then
cases.nlp_params() (every registered kind's) for each disturbance case.
Problem owns both layouts.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .. import model as mdl
from ..cases import NOMINAL, CaseSpec, case_layout, nlp_params, touchdown_twin
from .spec import NlpConfig

PHASES = ("descent", "stance", "ascent")
BODY = ("x", "y", "vx", "vy")
PARAMS = ("h0", "v0", "h1", "v1", "span", "r0_start", "dr0_start")
N_FIXED_PARAMS = len(PARAMS)


class NlpBuilder:
    """Decision variables and constraints with bounds, in insertion order."""

    def __init__(self):
        self._x, self._lbx, self._ubx = [], [], []
        self._g, self._lbg, self._ubg = [], [], []
        self.index = {}
        self.size = 0  # length of the decision vector so far
        self.cost = 0

    def var(self, name: str, shape, lb, ub) -> ca.SX:
        sym = ca.SX.sym(name, *shape)
        n = sym.numel()
        self.index[name] = (slice(self.size, self.size + n), shape)
        self.size += n
        self._x.append(ca.vec(sym))
        self._lbx.append(np.broadcast_to(np.asarray(lb, float), shape).ravel(order="F"))
        self._ubx.append(np.broadcast_to(np.asarray(ub, float), shape).ravel(order="F"))
        return sym

    def constrain(self, expr, lb=0.0, ub=0.0) -> None:
        expr = ca.vec(ca.SX(expr))
        n = expr.numel()
        self._g.append(expr)
        self._lbg.append(np.full(n, lb, float))
        self._ubg.append(np.full(n, ub, float))

    def equal(self, a, b) -> None:
        self.constrain(a - b)

    def arrays(self):
        x = ca.vertcat(*self._x)
        g = ca.vertcat(*self._g)
        return (
            x,
            g,
            np.concatenate(self._lbx),
            np.concatenate(self._ubx),
            np.concatenate(self._lbg),
            np.concatenate(self._ubg),
        )

    def unpack(self, xvec: np.ndarray, name: str) -> np.ndarray:
        sl, shape = self.index[name]
        return np.asarray(xvec[sl]).reshape(shape, order="F")

    def pack(self, xvec: np.ndarray, name: str, value) -> None:
        sl, shape = self.index[name]
        xvec[sl] = np.broadcast_to(np.asarray(value, float), shape).ravel(order="F")


@dataclass
class Phase:
    name: str
    body: ca.SX  # 4 x N
    setpoint: ca.SX  # 2 x N: r0, r0'
    accel: ca.SX  # 1 x N
    duration: ca.SX
    start_time: object  # SX expression: sum of earlier durations
    prefix: str = ""
    # Hermite-Simpson interval midpoints (state, set point), stance only
    midpoints: list = field(default_factory=list)
    deflection: ca.SX | None = None  # 1 x N, stance on compliant ground

    def state(self, j: int):
        """Collocated state at node j: the body, plus d on compliant ground."""
        if self.deflection is None:
            return self.body[:, j]
        return ca.vertcat(self.body[:, j], self.deflection[0, j])

    @property
    def n(self) -> int:
        return self.body.shape[1]

    def spacing(self):
        """Time between neighbouring nodes."""
        return self.duration / (self.n - 1)

    def times(self):
        h = self.spacing()
        return [self.start_time + j * h for j in range(self.n)]


@dataclass
class CaseBlock:
    """The NLP's variables of one case (its three phases and leg angle)."""

    index: int
    spec: dict  # cases.nlp_params() as SX (parameters; nominal: its constant values)
    theta: ca.SX
    ground: mdl.Ground | None = None  # None = rigid; else SX stiffness, damping
    phases: dict = field(default_factory=dict)

    def end_time(self):
        last = self.phases["ascent"]
        return last.start_time + last.duration


@dataclass
class Problem:
    """A built NLP plus what is needed to fill and read its vectors."""

    config: NlpConfig
    builder: NlpBuilder
    nlp: dict
    bounds: dict
    basis: object  # setpoint.TruncatedPowerBasis of a shared profile, else None
    n_cases: int

    @functools.cached_property
    def has_cost(self) -> bool:
        """False where the objective is identically zero (the robust problem
        without effort weight or slacks): then every feasible point is a
        solution, with zero multipliers."""
        return not ca.SX(self.nlp["f"]).is_zero()

    def zeros(self) -> np.ndarray:
        """A decision vector of this NLP, all zero."""
        return np.zeros(self.builder.size)

    def params(self, start, goal, cases, span=1.0, leg=mdl.FREE_LEG) -> np.ndarray:
        """The parameter vector of the cases asked for (CaseSpecs, nominal
        first: the caller's config's, never the config the problem was built
        for, which a cached problem shares with every config of its layout).
        Their layout (compliant or not, touchdown twins) must be the one the
        problem was built for."""
        if case_layout(cases) != case_layout(self.config.cases):
            raise ValueError("these cases do not have the layout the problem was built for")
        values = [c.nlp_values() for c in cases[1:]]
        return np.array([*start, *goal, span, *leg, *(v for row in values for v in row)], float)

    @staticmethod
    def param(params: np.ndarray, name: str) -> float:
        return float(params[PARAMS.index(name)])

    def pack(self, x: np.ndarray, name: str, value) -> None:
        self.builder.pack(x, name, value)

    def unpack(self, x: np.ndarray, name: str) -> np.ndarray:
        return self.builder.unpack(x, name)

    def has(self, name: str) -> bool:
        return name in self.builder.index

    def fill_case(self, x: np.ndarray, c: int, seed: dict) -> np.ndarray:
        """Copy a case seed (per-phase arrays, as read_case gives) into x."""
        self.pack(x, f"c{c}_theta", seed["theta"])
        for name in PHASES:
            ph = seed[name]
            for key in CASE_ARRAYS:
                if self.has(f"c{c}_{name}_{key}"):
                    self.pack(x, f"c{c}_{name}_{key}", ph[key])
            sp = np.asarray(ph["setpoint"])
            for j in range(sp.shape[1] - 1):
                if self.has(f"c{c}_{name}_mid{j}"):
                    self.pack(x, f"c{c}_{name}_mid{j}", ((sp[:, j] + sp[:, j + 1]) / 2)[:, None])
        return x

    def read_case(self, x: np.ndarray, c: int) -> dict:
        """Per-phase arrays of case c; accel is NaN where the NLP has none
        (robust: the acceleration is the shared profile); deflection is the
        ground's (zeros on rigid ground)."""
        out = {"theta": float(self.unpack(x, f"c{c}_theta")[0, 0])}
        for name in PHASES:
            ph = {key: self.unpack(x, f"c{c}_{name}_{key}") for key in ("body", "setpoint")}
            ph["duration"] = float(self.unpack(x, f"c{c}_{name}_duration")[0, 0])
            acc, defl = f"c{c}_{name}_accel", f"c{c}_{name}_deflection"
            n = ph["body"].shape[1]
            ph["accel"] = self.unpack(x, acc) if self.has(acc) else np.full((1, n), np.nan)
            ph["deflection"] = self.unpack(x, defl) if self.has(defl) else np.zeros((1, n))
            out[name] = ph
        return out


CASE_ARRAYS = ("body", "setpoint", "accel", "duration", "deflection")


class NlpInput:
    """How a plan method's input enters one NLP (PlanMethod.nlp_input builds
    one per NLP, before the cases; build_problem calls the hooks in order)."""

    basis = None  # the shared profile's setpoint.TruncatedPowerBasis, if any

    def node_accel(self, b: NlpBuilder, phase: Phase):
        """r0'' at the phase's nodes (1 x n): variables, or expressions."""
        raise NotImplementedError

    def midpoint_setpoint(self, b: NlpBuilder, phase: Phase, j: int):
        """(r0, r0') at the middle of node interval j (Hermite-Simpson)."""
        raise NotImplementedError

    def constrain_phase(self, b: NlpBuilder, phase: Phase) -> None:
        """Constraints of the input within a phase (after its dynamics)."""

    def constrain_joins(self, b: NlpBuilder, case: CaseBlock) -> None:
        """Constraints of the input where a case's phases join."""

    def constrain_case(self, b: NlpBuilder, case: CaseBlock) -> None:
        """Constraints of the input over a whole case (after its apexes)."""

    def finish(self, b: NlpBuilder, config: NlpConfig, nominal: CaseBlock):
        """Costs and limits of the input; returns the leg state (r0, r0') at
        the start apex, as a 2-vector expression."""
        raise NotImplementedError


def build_problem(config: NlpConfig) -> Problem:
    config.validate()
    b = NlpBuilder()
    specs = config.cases
    n_cases = len(specs)
    names = nlp_params()
    nc = len(names)
    params = ca.SX.sym("p", N_FIXED_PARAMS + nc * (n_cases - 1))
    h0, v0, h1, v1, span, r0_start, dr0_start = (params[i] for i in range(N_FIXED_PARAMS))
    case_params = [dict(zip(names, map(ca.SX, NOMINAL.nlp_values())))] + [
        {k: params[N_FIXED_PARAMS + nc * i + j] for j, k in enumerate(names)}
        for i in range(n_cases - 1)
    ]
    p = config.model

    inp = config.plan_method.nlp_input(b, config, span)
    cases = [
        _case_variables(b, config, c, case_params[c], specs[c].compliant, inp)
        for c in range(n_cases)
    ]
    for case in cases:
        _dynamics(b, config, case, inp)
        _phase_links(b, case)
        inp.constrain_joins(b, case)
        _guards_and_paths(b, p, case)
        _gait_limits(b, config, case)
        twin = cases[touchdown_twin(specs, case.index)]
        tol = config.plan_method.case_goal_tolerance(config) if case.index else 0.0
        band = config.plan_method.twin_goal_tolerance(config)
        _case_apexes(b, case, twin, (h0, v0, h1, v1), tol, band)
        inp.constrain_case(b, case)

    nominal = cases[0]
    b.cost += _apex_leg_cost(config, nominal)
    start_leg = inp.finish(b, config, nominal)

    # Leg state at the apexes (left open by the paper): the step starts either
    # from a given leg state or from a free one it must return to (periodic).
    if config.fixed_start_leg:
        b.equal(start_leg, ca.vertcat(r0_start, dr0_start))
    else:
        b.equal(nominal.phases["ascent"].setpoint[:, -1], start_leg)

    x, g, lbx, ubx, lbg, ubg = b.arrays()
    nlp = {"x": x, "p": params, "f": b.cost, "g": g}
    bounds = {"lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
    return Problem(config, b, nlp, bounds, inp.basis, n_cases)


def _case_variables(b: NlpBuilder, config: NlpConfig, c, spec, compliant, inp) -> CaseBlock:
    p = config.model
    theta = b.var(f"c{c}_theta", (1, 1), -1.2, 1.2)
    ground = CaseSpec.ground_in_frame(spec) if compliant else None
    case = CaseBlock(c, spec, theta, ground)
    start_time = ca.SX(0.0)
    body_lb = np.array([[-5.0], [0.0], [-1.0], [-10.0]])
    body_ub = np.array([[20.0], [5.0], [20.0], [10.0]])
    sp_lb = np.array([[p.r0_min], [-20.0]])
    sp_ub = np.array([[p.r0_max], [20.0]])
    for name, n in zip(PHASES, config.nodes):
        pre = f"c{c}_{name}"
        body = b.var(f"{pre}_body", (4, n), body_lb, body_ub)
        sp = b.var(f"{pre}_setpoint", (2, n), sp_lb, sp_ub)
        dur = b.var(f"{pre}_duration", (1, 1), 0.02, 3.0)
        phase = Phase(name, body, sp, None, dur, start_time, pre)
        if compliant and name == "stance":
            # Deflection d [l0], down positive: an undamped ground never pulls,
            # so d >= 0 is no restriction; the bound keeps IPOPT near it.
            phase.deflection = b.var(f"{pre}_deflection", (1, n), -0.1, 0.5)
        phase.accel = inp.node_accel(b, phase)
        case.phases[name] = phase
        start_time = start_time + dur
    return case


def _flight_rhs(body):
    return ca.vertcat(body[2], body[3], 0.0, -mdl.GRAVITY)


def _stance_rhs(p, ground, state, sp):
    return _stance_eval(p, ground, state, sp)[0]


def _stance_eval(p, ground, state, sp):
    """(state derivative, leg force, leg length) in stance; ground None = rigid."""
    derivative, force, length = mdl.stance(p, ground, state, sp[0], sp[1])
    return ca.vertcat(*derivative), force, length


def _dynamics(b: NlpBuilder, config: NlpConfig, case: CaseBlock, inp: NlpInput) -> None:
    p = config.model
    for phase in case.phases.values():
        h = phase.spacing()
        stance = phase.name == "stance"
        for j in range(phase.n - 1):
            xa, xb = phase.body[:, j], phase.body[:, j + 1]
            if not stance:
                fa, fb = _flight_rhs(xa), _flight_rhs(xb)
                b.equal(xb, xa + h / 2 * (fa + fb))
                continue
            xa, xb = phase.state(j), phase.state(j + 1)
            fa = _stance_rhs(p, case.ground, xa, phase.setpoint[:, j])
            fb = _stance_rhs(p, case.ground, xb, phase.setpoint[:, j + 1])
            if config.collocation == "trapezoidal":
                b.equal(xb, xa + h / 2 * (fa + fb))
            else:
                xm = (xa + xb) / 2 + h / 8 * (fa - fb)
                spm = inp.midpoint_setpoint(b, phase, j)
                phase.midpoints.append((xm, spm))
                fm = _stance_rhs(p, case.ground, xm, spm)
                b.equal(xb, xa + h / 6 * (fa + 4 * fm + fb))
        inp.constrain_phase(b, phase)


def _phase_links(b: NlpBuilder, case: CaseBlock) -> None:
    d, s, a = (case.phases[k] for k in PHASES)
    td_body, td_sp = d.body[:, -1], d.setpoint[:, -1]
    # Touchdown: the stance frame puts the foot at the origin.
    foot_dx = td_sp[0] * ca.sin(case.theta)
    b.equal(s.body[:, 0], ca.vertcat(-foot_dx, td_body[1], td_body[2], td_body[3]))
    b.equal(a.body[:, 0], s.body[:, -1])
    if s.deflection is not None:
        b.equal(s.deflection[0, 0], 0.0)  # each step lands on an undeflected patch


def _guards_and_paths(b: NlpBuilder, p, case: CaseBlock) -> None:
    d, s = case.phases["descent"], case.phases["stance"]
    cos_t = ca.cos(case.theta)
    # Touchdown guard (rp = 0 in descending flight, see docs/design.md), foot above
    # ground before it.
    b.equal(mdl.touchdown_guard(d.body[1, -1], d.setpoint[0, -1], 0.0, cos_t), 0.0)
    for j in range(d.n - 1):
        b.constrain(mdl.touchdown_guard(d.body[1, j], d.setpoint[0, j], 0.0, cos_t), 0.0, np.inf)
    # Lift-off guard, and a leg that pushes (never pulls) throughout stance.
    forces = [_stance_eval(p, case.ground, s.state(j), s.setpoint[:, j])[1] for j in range(s.n)]
    b.equal(forces[-1], 0.0)
    for f in forces[:-1]:
        b.constrain(f, 0.0, np.inf)


def _gait_limits(b: NlpBuilder, config: NlpConfig, case: CaseBlock) -> None:
    """config.limits at the stance nodes and midpoints of a case (gait.GaitLimits)."""
    lim, p = config.limits, config.model
    if not lim.active:
        return
    s = case.phases["stance"]
    points = [(s.state(j), s.setpoint[:, j]) for j in range(s.n)] + s.midpoints
    for state, sp in points:
        _, force, r = _stance_eval(p, case.ground, state, sp)
        if lim.max_leg_force:
            b.constrain(force, -np.inf, lim.max_leg_force)
        if lim.min_leg_length:
            b.constrain(r, lim.min_leg_length, np.inf)
        if lim.max_compression:
            b.constrain(sp[0] - r, -np.inf, lim.max_compression)


def _apex_leg_cost(config: NlpConfig, nominal: CaseBlock):
    """Preference for a set point at the goal apex (0 when none is set)."""
    lim = config.limits
    if not lim.apex_leg_length:
        return ca.SX(0.0)
    r0_end = nominal.phases["ascent"].setpoint[0, -1]
    return lim.apex_leg_weight * (r0_end - lim.apex_leg_length) ** 2


def _case_apexes(
    b: NlpBuilder, case: CaseBlock, twin: CaseBlock, apexes, tol=0.0, band=0.0
) -> None:
    """Start and goal apex of a case in its own frame, the goal within tol
    (PlanMethod.case_goal_tolerance); a case that touches down with
    an earlier one (its twin) has its leg angle and a goal slack, in the
    cost, or where band > 0 (PlanMethod.twin_goal_tolerance) a goal within
    +-band, no cost."""
    h0, v0, h1, v1 = apexes
    sp = case.spec
    slack = None
    if twin is not case:
        slack = b.var(f"c{case.index}_goal_slack", (1, 1), 0.0, band or 1.0)
        if not band:
            b.cost += slack
    y_start, v_start = CaseSpec.start_in_frame(sp, h0, v0)
    _apex_conditions(b, case, y_start, v_start, h1, v1, slack, tol)
    if twin is not case:
        b.equal(case.theta, twin.theta)


def _apex_conditions(
    b: NlpBuilder, case: CaseBlock, y_start, v_start, y_goal, v_goal, slack=None, tol=0.0
):
    """Start apex exactly; goal apex exactly (within +-tol in height and
    speed where tol > 0: the robust method's case_goal_tolerance), or within
    +-slack in height and speed. Why a slack: a case that touches down with
    an earlier one (equal drop: a soft-ground or a start-speed-error case)
    meets the same input at the same time with the same leg angle, its stance
    overlapping its twin's.
    Exactly, IPOPT finds that locally infeasible (start speed +-0.01; the
    height cases with one soft ground at 2-10x the leg's stiffness; even 40
    control points), and where it converged (one soft case alone) the testing
    simulation showed goal errors of 0.04-0.16: the stance nodes resolve the
    ground's fast mode (time constant about (b + b_g) / k_g, 0.009 at 10x the
    leg's stiffness, against a node spacing near 0.013) too coarsely, and an
    exact goal let the NLP live off that error. So such cases get their goal
    as closely as the input allows: each has a slack, its larger goal error
    (height or speed, leg units), and the cost is the sum of the slacks; with
    it the plan's goal errors and the simulation's agree (test_cases.py)."""
    first = case.phases["descent"].body[:, 0]
    last = case.phases["ascent"].body[:, -1]
    b.equal(first, ca.vertcat(0.0, y_start, v_start, 0.0))
    if slack is None:
        band = np.array([tol, tol, 0.0])  # an apex: vertical speed 0 exactly
        b.constrain(last[1:] - ca.vertcat(y_goal, v_goal, 0.0), -band, band)
        return
    b.equal(last[3], 0.0)
    for err in (last[1] - y_goal, last[2] - v_goal):
        b.constrain(err + slack, 0.0, np.inf)
        b.constrain(slack - err, 0.0, np.inf)


def violation(x, g, lbx, ubx, lbg, ubg) -> float:
    """The largest violation of a bound or constraint (0 where all hold)."""
    return max(
        float(np.max(np.maximum(lbg - g, g - ubg), initial=0.0)),
        float(np.max(np.maximum(lbx - x, x - ubx), initial=0.0)),
        0.0,
    )


def sag(accel_max: float, h):
    """How far a function with |f''| <= accel_max can leave the chord over an
    interval of length h: accel_max h^2 / 8. Limits imposed at samples with
    this margin hold between the samples too."""
    return accel_max * h**2 / 8


def stop_in_range(b: NlpBuilder, config: NlpConfig, r0, dr0) -> None:
    """After its end the plan brakes the set point to rest (setpoint.braking_tail);
    where it comes to rest must be inside the range."""
    brake = config.tail_brake * config.model.accel_max
    stop = r0 + dr0 * ca.fabs(dr0) / (2 * brake)
    b.constrain(stop, config.model.r0_min, config.model.r0_max)
