"""Warm-start methods for robust re-solves from a gait library, side by side.

For --requests random start/goal apexes inside the library's range (seed 1),
each method starts from the nearest library entry and is timed on the solve
alone (no plan read-out), all in the same run:

- ipopt-exact: IPOPT warm start (primal-dual point), exact Hessian.
- ipopt-lbfgs: the planner's default: IPOPT with an L-BFGS Hessian, at most
  quasi_newton_warm_iter iterations, then ipopt-exact if it has not converged.
- tangent+ipopt: a parametric-sensitivity predictor (the entry's solution moved
  along dx/dp from its KKT system, active set from the multipliers) followed by
  ipopt-exact as the corrector.
- sqp: CasADi's sqpmethod with the qrqp QP solver, exact Hessian (--sqp; slow).

    python bench/warm_methods.py LIBRARY.npz [--requests 30] [--sqp]
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from aslip_planner_ros.core.nlp import ipopt
from aslip_planner_ros.core.solve import solver as S
from aslip_planner_ros.core.solve.library import GaitLibrary

N_VARYING = 4  # start height, start speed, goal height, goal speed lead the parameters


class Tangent:
    """dx/dp and dlam_g/dp at a solution, from its KKT system."""

    def __init__(self, problem):
        nlp = problem.nlp
        x, p, g = nlp["x"], nlp["p"], nlp["g"]
        lam = ca.SX.sym("lam", g.shape[0])
        grad = ca.gradient(nlp["f"] + ca.dot(lam, g), x)
        self.kkt = ca.Function(
            "kkt",
            [x, p, lam],
            [
                ca.jacobian(grad, x),
                ca.jacobian(grad, p[:N_VARYING]),
                ca.jacobian(g, x),
                ca.jacobian(g, p[:N_VARYING]),
            ],
        )
        b = problem.bounds
        self.eq = np.ravel(b["lbg"]) == np.ravel(b["ubg"])

    def __call__(self, entry, params, active=1e-8):
        h, hp, j, gp = (_csc(m) for m in self.kkt(entry.x, params, entry.lam_g))
        rows = self.eq | (np.abs(entry.lam_g) > active)
        free = np.abs(entry.lam_x) <= active
        jf = j[rows][:, free]
        nf, na = int(free.sum()), int(rows.sum())
        # The robust problem has no cost, so its solutions are not unique and
        # the KKT matrix is singular: regularise it slightly.
        k = sp.bmat(
            [[h[free][:, free] + 1e-9 * sp.eye(nf), jf.T], [jf, -1e-12 * sp.eye(na)]], format="csc"
        )
        rhs = -np.vstack([hp[free].toarray(), gp[rows].toarray()])
        sol = spla.splu(k).solve(rhs)
        dx = np.zeros((len(entry.x), N_VARYING))
        dx[free] = sol[:nf]
        dlam = np.zeros((len(entry.lam_g), N_VARYING))
        dlam[rows] = sol[nf:]
        return dx, dlam


def _csc(m):
    r, c = m.sparsity().get_triplet()
    return sp.csc_matrix((np.asarray(m.nonzeros()), (r, c)), shape=m.shape)


def violation(problem, x, g):
    b = problem.bounds
    return max(
        float(np.max(np.maximum(np.ravel(b["lbg"]) - g, 0))),
        float(np.max(np.maximum(g - np.ravel(b["ubg"]), 0))),
        float(np.max(np.maximum(np.ravel(b["lbx"]) - x, 0))),
        float(np.max(np.maximum(x - np.ravel(b["ubx"]), 0))),
    )


# Each method: (cfg, request, entry, params) -> (converged, iterations).
def ipopt_exact(cfg, q, entry, params):
    raw = S.solve_warm(cfg, q[:2], q[2:], entry, ipopt.WARM)
    return raw.stats.success, raw.stats.iterations


def ipopt_lbfgs(cfg, q, entry, params):
    raw = S.solve_warm(cfg, q[:2], q[2:], entry, ipopt.WARM_LBFGS)
    if raw.stats.success:
        return True, raw.stats.iterations
    ok, it = ipopt_exact(cfg, q, entry, params)
    return ok, raw.stats.iterations + it


def tangent_ipopt(tangent, problem):
    b = problem.bounds

    def run(cfg, q, entry, params):
        p_entry = S.make_params(cfg, entry.key[:2], entry.key[2:], span=entry.span)
        dx, dlam = tangent(entry, p_entry)
        dp = np.asarray(q) - np.asarray(entry.key)
        x0 = np.clip(entry.x + dx @ dp, np.ravel(b["lbx"]), np.ravel(b["ubx"]))
        lam = (entry.lam_x, entry.lam_g + dlam @ dp)
        raw = ipopt.solve(cfg, params, x0, lam=lam, mode=ipopt.WARM)
        return raw.stats.success, raw.stats.iterations

    return run


def sqp_method(cfg, problem):
    opts = {
        "qpsol": "qrqp",
        "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "tol_pr": cfg.tol,
        "tol_du": cfg.tol,
        "max_iter": 30,
        "error_on_fail": False,
    }
    sqp = ca.nlpsol("sqp", "sqpmethod", problem.nlp, opts)

    def run(cfg, q, entry, params):
        lam = {"lam_x0": entry.lam_x, "lam_g0": entry.lam_g}
        sol = sqp(x0=entry.x, p=params, **lam, **problem.bounds)
        st = sqp.stats()
        ok = st["success"] and violation(problem, np.ravel(sol["x"]), np.ravel(sol["g"])) < 1e-6
        return bool(ok), st.get("iter_count", -1)

    return run


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("library")
    ap.add_argument("--requests", type=int, default=30)
    ap.add_argument("--sqp", action="store_true", help="also time sqpmethod + qrqp")
    ns = ap.parse_args()
    lib = GaitLibrary.load(ns.library)
    cfg = lib.config.with_(method="robust")
    S.prepare(cfg, lib)
    problem, _, _ = ipopt.solver_for(cfg, ipopt.WARM)
    methods = {
        "ipopt-exact": ipopt_exact,
        "ipopt-lbfgs": ipopt_lbfgs,
        "tangent+ipopt": tangent_ipopt(Tangent(problem), problem),
    }
    if ns.sqp:
        methods["sqp"] = sqp_method(cfg, problem)
    lo, hi = lib.bounds
    pts = np.random.default_rng(1).uniform(lo, hi, size=(ns.requests, 4))
    rows = {name: [] for name in methods}
    for q in pts:
        entry = lib.nearest("robust", q[:2], q[2:])[0]
        params = S.make_params(cfg, q[:2], q[2:], span=entry.span)
        for name, run in methods.items():
            t0 = time.perf_counter()
            ok, it = run(cfg, q, entry, params)
            rows[name].append((time.perf_counter() - t0, ok, it))
    print(f"{ns.requests} robust warm re-solves from the nearest entry of {ns.library}")
    for name, r in rows.items():
        t, ok, it = (np.array(c, float) for c in zip(*r))
        print(
            f"{name:<14} solved {int(ok.sum()):>3}/{len(t)}  median {1e3 * np.median(t):7.1f} ms"
            f"  p95 {1e3 * np.percentile(t, 95):7.1f} ms  median iterations {np.median(it):.0f}"
        )


if __name__ == "__main__":
    main()
