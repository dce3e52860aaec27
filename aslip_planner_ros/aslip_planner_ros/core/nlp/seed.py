"""Initial guesses: a passive bounce that is dynamically consistent.

With the set point held still, the step is a damped spring-mass bounce. The
touchdown angle is picked from a short scan so that stance is close to
symmetric (lift-off height near touchdown height), which puts the seed near
the steady gaits the planner is asked for.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from .. import model as mdl

SEED_R0 = mdl.FREE_LEG[0]


def _passive_stance(p, theta, y_td, vx, vy, r0):
    def rhs(_t, s):
        ax, ay = mdl.stance_accel(p, s[0], s[1], s[2], s[3], r0, 0.0)
        return [s[2], s[3], ax, ay]

    def liftoff(_t, s):
        return mdl.leg_force(p, s[0], s[1], s[2], s[3], r0, 0.0)

    def fall(_t, s):
        return s[1] - 0.05

    liftoff.terminal, liftoff.direction = True, -1
    fall.terminal = True
    s0 = [-r0 * math.sin(theta), y_td, vx, vy]
    sol = solve_ivp(
        rhs,
        (0.0, 3.0),
        s0,
        events=(liftoff, fall),
        rtol=1e-6,
        atol=1e-8,
        dense_output=True,
        max_step=0.05,
    )
    if sol.t_events[0].size == 0:
        return None
    return sol.t_events[0][0], sol.sol


def passive_seed(p: mdl.ModelParams, start, goal, nodes) -> dict:
    h0, v0 = start
    best = None
    r0 = SEED_R0
    for theta in np.linspace(0.05, 0.7, 8):
        y_td = r0 * math.cos(theta)
        if h0 <= y_td:
            continue
        t_d = math.sqrt(2.0 * (h0 - y_td))
        out = _passive_stance(p, theta, y_td, v0, -t_d, r0)
        if out is None:
            continue
        t_s, traj = out
        lo = traj(t_s)
        if lo[3] <= 0:
            continue
        score = abs(lo[1] - y_td) + abs(lo[0] - r0 * math.sin(theta))
        if best is None or score < best[0]:
            best = (score, theta, t_d, t_s, traj)
    if best is None:  # no bounce found: a plain guess still lets IPOPT start
        theta, t_d, t_s = 0.3, math.sqrt(max(2.0 * (h0 - r0 * math.cos(0.3)), 0.01)), 0.4
        traj = None
    else:
        _, theta, t_d, t_s, traj = best
    return _phase_arrays(theta, h0, v0, t_d, t_s, traj, r0, nodes)


def _phase_arrays(theta, h0, v0, t_d, t_s, traj, r0, nodes):
    nd, ns, na = nodes
    seed = {"theta": theta}
    t = np.linspace(0.0, t_d, nd)
    seed["descent"] = _phase(np.vstack([v0 * t, h0 - t**2 / 2, np.full(nd, v0), -t]), t_d, r0)
    t = np.linspace(0.0, t_s, ns)
    if traj is not None:
        stance = traj(t)
    else:
        x0 = -r0 * math.sin(theta)
        stance = np.vstack(
            [
                x0 + v0 * t,
                np.full(ns, r0 * math.cos(theta)),
                np.full(ns, v0),
                np.linspace(-t_d, t_d, ns),
            ]
        )
    seed["stance"] = _phase(stance, t_s, r0)
    lo = stance[:, -1]
    t_a = max(lo[3], 0.05)
    t = np.linspace(0.0, t_a, na)
    ascent = np.vstack(
        [lo[0] + lo[2] * t, lo[1] + lo[3] * t - t**2 / 2, np.full(na, lo[2]), lo[3] - t]
    )
    seed["ascent"] = _phase(ascent, t_a, r0)
    return seed


def _phase(body, duration, r0):
    n = body.shape[1]
    return {
        "body": body,
        "setpoint": np.vstack([np.full(n, r0), np.zeros(n)]),
        "accel": np.zeros((1, n)),
        "duration": duration,
    }
