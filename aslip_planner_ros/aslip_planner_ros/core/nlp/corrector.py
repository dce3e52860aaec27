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
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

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
    kkt = ca.blockcat([[ca.SX.eye(n), jac.T], [jac, -ca.diag(hold)]])
    kkt_fun = ca.Function(f"{name}_kkt", [x, p, *extra], [residual, kkt])
    X = ca.MX.sym("x", n)
    E = [ca.MX.sym(f"e{i}", e.numel()) for i, e in enumerate(extra)]
    res, K = kkt_fun(X, P, *E)
    sol = ca.solve(K, ca.vertcat(ca.MX.zeros(n), -res), "ldl")
    return ca.Function(name, [X, P, *E], [sol[:n]])
