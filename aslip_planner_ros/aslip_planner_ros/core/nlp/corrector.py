"""Newton corrector: a solution of an NLP without cost from a nearby one.

An NLP without cost (Problem.has_cost False: the robust problem of the paper,
a constraint-satisfaction problem) is solved by any point that meets every
constraint and bound, with zero multipliers. A request near a stored solution
(a gait library entry) differs from it only in the NLP's parameters, so
Newton's method on the equality constraints, with the minimum-norm step,
reaches such a point in a few steps. An inequality or bound that the result
breaks is then held at the limit it broke (its row joins the equalities, a
variable is fixed at its bound) for one more round; a point is returned as a
solution only if every constraint and bound holds within tol, so a limit is
never traded for speed. Where the corrector does not get there (a neighbour
too far, a limit the goal does not let it hold), the caller runs IPOPT.

The step solves the KKT system of min |dx|^2 s.t. J dx = -c,

    [ I   J' ] [ dx ]   [  0 ]
    [ J  -eI ] [ -y ] = [ -c ],

with e = REGULARISATION. With e > 0 the matrix is quasi-definite, so an LDL'
factorisation exists in every symmetric pivot order and CasADi's `ldl`, which
does not pivot, factorises it (about 1 ms here against 5 ms for MUMPS); e is
far below the square of J's smallest singular value (about 1e-5 on the robust
problem), so the step is Newton's. Each step is one CasADi call (Jacobian, KKT
matrix, factorisation, solve, 2-3 ms) where an IPOPT iteration costs 10-13
ms; from the nearest of a 361-entry library, 3-4 steps (bench/replan_latency.py).

A step prepared a step ahead is answered at its apex, but the apex a robot
measures is never the one predicted. Preparation also factorises that KKT
matrix at the prepared solution (NewtonCorrector.factorise, in spare time);
the request is then answered by chord steps (ChordCorrector: Newton's steps
with that matrix held, so each is one constraint evaluation and one
back-substitution). The first chord step from the prepared point with the
measured apex's parameters is the tangent predictor of parametric
sensitivity, dx = -J_x^+ J_p dp; the ones after it correct what the
linearisation left, to the same tol and limits as every other solution
(acados' real-time iteration splits preparation from feedback the same way).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse.linalg as sla
from scipy.sparse import csc_matrix

from .problem import violation

# The (2,2) block of the quasi-definite KKT matrix. 1e-8 and 1e-10 stalled
# at violations of 1e-7 and 1e-8 (the bias of the regularisation along J's
# smallest singular directions); at 1e-14 the steps reach the violations of
# MUMPS (which pivots) on the unregularised matrix, step for step.
REGULARISATION = 1e-14
# Fractions of the Newton step tried, largest first, until one reduces the
# equality residual (its 2-norm, for which the Newton step is a descent
# direction).
STEP_FRACTIONS = (1.0, 0.5, 0.25, 0.125)
# A Newton step longer than this in some variable (they are in leg lengths,
# sqrt(l0/g) and their ratios, of order 1) ends the corrector: from a library
# neighbour the steps that converged were at most 0.4; the longer ones came
# from nearly singular systems (a limit held that the goal does not allow)
# and led nowhere.
MAX_STEP = 1.0
# Times the inequalities and bounds that a corrected point breaks are added
# to the held rows (at the limit broken) and the correction goes on.
ACTIVE_SET_ROUNDS = 1
# A chord step must shrink the equality residual (max norm) by at least this
# factor, or the chord corrector gives up (the caller then runs Newton's
# steps and IPOPT): the contraction rate of chord steps is the distance from
# the point the matrix was factorised at, so a slow one means a request too
# far from it for the held matrix to be worth it.
CHORD_CONTRACTION = 0.5
# Chord steps at most (PlannerConfig.chord_steps, the same default), about
# 1 ms each: 100 requests with estimate noise of 5 mm / 0.01 sqrt(g l0) about
# 10 wide prepared steps mostly took 3-5 to reach tol = 1e-9; the ones that
# contracted slowly (0.2-0.35 a step, from a residual of 1e-2) ran out of 8
# steps at 1e-7, where Newton's steps (about 3 ms each) took 4-5.
CHORD_STEPS = 16
# Rounds in which the chord steps hold what they broke (an inequality or a
# bound, at the limit broken): the prepared step's requests that broke one
# broke 1-2 near-active limits (a ground-force or clearance row of a case).
CHORD_ROUNDS = 2
# Relative singular-value cut of the least-squares solve of the held rows'
# Schur complement (B K^-1 B' + eI, e = REGULARISATION): redundant rows give
# eigenvalues near e, far below the others' (of order 1).
SCHUR_RCOND = 1e-10
# SuperLU's ordering and pivot threshold for the held KKT matrix (symmetric
# in structure): minimum degree on J'+J with threshold pivoting that prefers
# the diagonal had a third of the fill of the default column ordering with
# partial pivoting (1.7e5 against 4.9e5 nonzeros), 12 against 20 ms to
# factorise, 0.23 against 0.44 ms a solve, the same residuals; no pivoting at
# all (threshold 0) was unstable on the 1e-14 block.
CHORD_ORDERING = "MMD_AT_PLUS_A"
CHORD_PIVOT_THRESHOLD = 0.1


def _csc(dm: ca.DM):
    """A sparse CasADi matrix as scipy's CSC, from its own pattern arrays
    (DM.sparse() took 12-14 ms on the robust problem's KKT matrix, this 5)."""
    pattern = dm.sparsity()
    rows, starts = np.array(pattern.row()), np.array(pattern.colind())
    return csc_matrix((np.array(dm.nonzeros()), rows, starts), shape=dm.shape)


@dataclass
class Correction:
    """The corrector's result: the last point x, whether it solves the NLP
    (violation of every constraint and bound <= tol), the Newton steps taken,
    that violation and the wall time [s]."""

    x: np.ndarray
    success: bool
    steps: int
    violation: float
    wall_time: float


class NewtonCorrector:
    """Built once per NLP: CasADi functions of its constraints and of one
    Newton direction (Jacobian, KKT matrix, LDL' factorisation, solve) on a
    chosen set of constraint rows with a chosen set of variables held."""

    def __init__(self, problem, regularisation: float = REGULARISATION):
        nlp, bnd = problem.nlp, problem.bounds
        x, p, g = nlp["x"], nlp["p"], nlp["g"]
        self.lbx, self.ubx = np.asarray(bnd["lbx"], float), np.asarray(bnd["ubx"], float)
        self.lbg, self.ubg = np.asarray(bnd["lbg"], float), np.asarray(bnd["ubg"], float)
        self.equality = self.lbg == self.ubg
        n, m = x.numel(), g.numel()
        eq = np.flatnonzero(self.equality).tolist()
        P = ca.MX.sym("p", p.numel())
        # The first round: the equality rows, every variable free.
        self._direction_eq = _direction(
            x, p, g[eq] - ca.DM(self.lbg[eq]), [], P, regularisation, "newton_eq"
        )
        # Later rounds: rows (1 where a constraint is held at target) and free
        # (1 where a variable may move) as masks, one sparsity for every choice.
        rows, free, target = ca.SX.sym("rows", m), ca.SX.sym("free", n), ca.SX.sym("target", m)
        self._direction_held = _direction(
            x,
            p,
            rows * (g - target),
            [rows, free, target],
            P,
            regularisation,
            "newton_held",
            rows=rows,
            free=free,
        )
        self._g = ca.Function("newton_g", [x, p], [g])
        self._eq = np.flatnonzero(self.equality)
        jac_eq = ca.jacobian(g[eq], x)
        hold_eq = regularisation * ca.DM.ones(len(eq))
        self._kkt_eq = ca.Function("newton_eq_kkt", [x, p], [_kkt_matrix(jac_eq, hold_eq)])
        self._jac_g = ca.Function("newton_jac_g", [x, p], [ca.jacobian(g, x)])
        self._n, self.regularisation = n, regularisation

    def factorise(self, x, params, pause=None) -> ChordCorrector:
        """The chord corrector of the point x (a solution for params): the
        KKT matrix of the equality rows, evaluated and factorised there.
        pause (a callable, or None) is called between the parts (each tens
        of ms that cannot stop: ipopt.checkpoint)."""
        t0 = time.perf_counter()
        kkt = _csc(self._kkt_eq(x, params))
        lu = sla.splu(kkt, permc_spec=CHORD_ORDERING, diag_pivot_thresh=CHORD_PIVOT_THRESHOLD)
        spent = time.perf_counter() - t0
        if pause is not None:
            pause()
        t1 = time.perf_counter()
        jac = _csc(self._jac_g(x, params)).tocsr()  # every row: the border of held limits
        x0 = np.asarray(x, float).copy()
        return ChordCorrector(self, x0, lu, jac, spent + time.perf_counter() - t1)

    def violation(self, x, g) -> float:
        return violation(x, g, self.lbx, self.ubx, self.lbg, self.ubg)

    def correct(self, x0, params, tol: float, max_steps: int, stop=None) -> Correction:
        """Damped Newton steps from x0 on the equality constraints; an
        inequality or bound the result breaks is then held at that limit
        (ACTIVE_SET_ROUNDS times at most). Ends at success (every constraint
        and bound within tol), after max_steps, when no step fraction reduces
        the residual, or when stop() says so."""
        t0 = time.perf_counter()
        x = np.asarray(x0, float).copy()
        rows = self.equality.astype(float)
        free = np.ones_like(x)
        target = np.where(self.equality, self.lbg, 0.0)
        g = np.asarray(self._g(x, params)).ravel()
        steps = 0
        for held_round in range(ACTIVE_SET_ROUNDS + 1):
            first = held_round == 0
            while steps < max_steps and not (stop is not None and stop()):
                res = rows * (g - target)
                merit = float(np.linalg.norm(res))
                if np.max(np.abs(res), initial=0.0) <= tol:
                    break
                if first:
                    dx = np.asarray(self._direction_eq(x, params)).ravel()
                else:
                    dx = np.asarray(self._direction_held(x, params, rows, free, target)).ravel()
                steps += 1
                if not np.max(np.abs(dx), initial=0.0) <= MAX_STEP:
                    return self._result(x, g, steps, t0, tol)  # far from any solution
                for alpha in STEP_FRACTIONS:
                    x_t = x + alpha * dx
                    g_t = np.asarray(self._g(x_t, params)).ravel()
                    m_t = float(np.linalg.norm(rows * (g_t - target)))
                    if np.isfinite(m_t) and m_t <= (1.0 - 1e-4 * alpha) * merit:
                        break
                else:
                    return self._result(x, g, steps, t0, tol)  # no descent: give up
                x, g = x_t, g_t
            if self.violation(x, g) <= tol or steps >= max_steps:
                break
            # Hold what the result breaks at the limit it breaks.
            low, high = g < self.lbg - tol, g > self.ubg + tol
            rows[low | high] = 1.0
            target[low], target[high] = self.lbg[low], self.ubg[high]
            out = (x < self.lbx - tol) | (x > self.ubx + tol)
            x = np.clip(x, self.lbx, self.ubx)
            free[out] = 0.0
            g = np.asarray(self._g(x, params)).ravel()
        return self._result(x, g, steps, t0, tol)

    def _result(self, x, g, steps, t0, tol) -> Correction:
        viol = self.violation(x, g)
        return Correction(x, viol <= tol, steps, viol, time.perf_counter() - t0)


class ChordCorrector:
    """Chord steps from a solution x0 with the KKT matrix factorised there
    (NewtonCorrector.factorise): the feedback phase of a prepared step.

    An inequality or bound that the steps break is then held at the limit it
    broke, as the Newton corrector holds it, without a new factorisation: the
    held rows A (their Jacobian rows at x0, unit rows for bounds) border the
    factorised matrix K, and the bordered system [[K, B'], [B, -eI]] (B = [A,
    0]) is solved through K and the small Schur complement B K^-1 B' + eI (one
    solve with K per held row, once per round)."""

    def __init__(self, newton: NewtonCorrector, x0: np.ndarray, lu, jac, factorise_s: float):
        self.newton, self.x0, self._lu, self._jac = newton, x0, lu, jac
        self.factorise_s = factorise_s  # preparation time [s]

    def correct(self, params, tol: float, max_steps: int = CHORD_STEPS, stop=None) -> Correction:
        """Chord steps from x0 for params until every constraint and bound
        holds within tol (success), a step shrinks the residual of the held
        rows by less than CHORD_CONTRACTION, max_steps, or stop() says so; an
        inequality or bound broken when the held rows hold is held at its
        limit from there (CHORD_ROUNDS times at most)."""
        t0 = time.perf_counter()
        nw = self.newton
        x = self.x0.copy()
        g = np.asarray(nw._g(x, params)).ravel()
        steps = 0
        rows, cols = np.zeros(0, int), np.zeros(0, int)  # held inequality rows, bounds
        row_target, col_target = np.zeros(0), np.zeros(0)
        border = None
        for held_round in range(CHORD_ROUNDS + 1):
            res = _held_residual(nw, x, g, rows, row_target, cols, col_target)
            size = float(np.max(np.abs(res), initial=0.0))
            while size > tol and steps < max_steps and not (stop is not None and stop()):
                dx = self._step(res, border)
                steps += 1
                if not np.max(np.abs(dx), initial=0.0) <= MAX_STEP:
                    return self._result(x, g, steps, t0, tol)
                x_t = x + dx
                g_t = np.asarray(nw._g(x_t, params)).ravel()
                res_t = _held_residual(nw, x_t, g_t, rows, row_target, cols, col_target)
                size_t = float(np.max(np.abs(res_t), initial=0.0))
                if not size_t <= CHORD_CONTRACTION * size:
                    if size_t < size:  # keep the better point, then give up
                        x, g = x_t, g_t
                    return self._result(x, g, steps, t0, tol)
                x, g, res, size = x_t, g_t, res_t, size_t
            if size > tol or nw.violation(x, g) <= tol or held_round == CHORD_ROUNDS:
                break
            # Hold what the point breaks at the limit it breaks.
            low, high = g < nw.lbg - tol, g > nw.ubg + tol
            broke = np.flatnonzero(low | high)
            rows = np.concatenate([rows, broke])
            row_target = np.concatenate([row_target, np.where(low, nw.lbg, nw.ubg)[broke]])
            below, above = x < nw.lbx - tol, x > nw.ubx + tol
            out = np.flatnonzero(below | above)
            cols = np.concatenate([cols, out])
            col_target = np.concatenate([col_target, np.where(below, nw.lbx, nw.ubx)[out]])
            border = self._border(rows, cols)
            if border is None:
                break
        return self._result(x, g, steps, t0, tol)

    def _step(self, res, border):
        """The chord step for the held rows' residual res (the equality rows
        first, then the border's rows)."""
        n, m_eq = self.newton._n, len(self.newton._eq)
        rhs = np.concatenate([np.zeros(n), -res[:m_eq]])
        w = self._lu.solve(rhs)
        if border is not None:
            a, k_inv_bt, schur = border
            # Held rows are often redundant (the profile's set point held at its
            # bound in each case that samples it): a least-squares solve of the
            # complement takes the consistent part; an inconsistent one does
            # not contract, and the steps give up.
            v = np.linalg.lstsq(schur, a @ w[:n] + res[m_eq:], rcond=SCHUR_RCOND)[0]
            w = w - k_inv_bt @ v
        return w[:n]

    def _border(self, rows, cols):
        """(A, K^-1 B', Schur complement) of the held rows, or None when the
        complement is not finite."""
        n, m_eq = self.newton._n, len(self.newton._eq)
        a = np.zeros((len(rows) + len(cols), n))
        if len(rows):
            a[: len(rows)] = self._jac[rows].toarray()
        a[np.arange(len(rows), len(rows) + len(cols)), cols] = 1.0
        bt = np.vstack([a.T, np.zeros((m_eq, a.shape[0]))])
        k_inv_bt = self._lu.solve(bt)
        schur = a @ k_inv_bt[:n] + self.newton.regularisation * np.eye(a.shape[0])
        if not np.isfinite(schur).all():
            return None
        return a, k_inv_bt, schur

    def _result(self, x, g, steps, t0, tol) -> Correction:
        viol = self.newton.violation(x, g)
        return Correction(x, viol <= tol, steps, viol, time.perf_counter() - t0)


def _held_residual(nw, x, g, rows, row_target, cols, col_target) -> np.ndarray:
    """The residual of the equality rows, then of the held inequality rows
    and bounds (value minus the limit held)."""
    return np.concatenate([g[nw._eq] - nw.lbg[nw._eq], g[rows] - row_target, x[cols] - col_target])


def _kkt_matrix(jac, hold):
    """The quasi-definite KKT matrix [[I, J'], [J, -diag(hold)]] of the
    minimum-norm Newton step (module docstring)."""
    return ca.blockcat([[ca.SX.eye(jac.size2()), jac.T], [jac, -ca.diag(hold)]])


def _direction(x, p, residual, extra, P, regularisation, name, rows=None, free=None):
    """A CasADi function (x, p, *extra) -> the minimum-norm Newton step on
    residual(x, p) = 0, by LDL' of the quasi-definite KKT matrix (module
    docstring); rows and free mask the Jacobian's rows and columns."""
    n, m = x.numel(), residual.numel()
    jac = ca.jacobian(residual, x)
    hold = regularisation * ca.DM.ones(m)
    if free is not None:
        jac = jac @ ca.diag(free)
        hold = regularisation * rows + (1 - rows)  # a row left out gets y = 0
    kkt_fun = ca.Function(f"{name}_kkt", [x, p, *extra], [residual, _kkt_matrix(jac, hold)])
    X = ca.MX.sym("x", n)
    E = [ca.MX.sym(f"e{i}", e.numel()) for i, e in enumerate(extra)]
    res, K = kkt_fun(X, P, *E)
    sol = ca.solve(K, ca.vertcat(ca.MX.zeros(n), -res), "ldl")
    return ca.Function(name, [X, P, *E], [sol[:n]])
