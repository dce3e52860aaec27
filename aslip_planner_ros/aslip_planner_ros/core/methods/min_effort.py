"""The minimum-effort plan (the paper's nominal plan): the nominal case
alone, an acceleration variable at every node (linear between nodes, the set
point integrated from it exactly), the integral of r0''^2 as the cost, and
the paper's fixed-foot touchdown policy."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..cases import NOMINAL
from ..model import FREE_LEG
from ..nlp import ipopt
from ..nlp.problem import NlpInput, sag, stop_in_range
from ..nlp.readout import nominal_accel, published_profile
from ..nlp.seed import passive_seed
from ..plan import CaseTrajectory, SetpointProfile, TouchdownSchedule
from ..setpoint import node_interval_setpoint, piecewise_linear_accel
from .base import PlanMethod


class MinEffort(PlanMethod):
    name = "min_effort"

    def cases(self, config) -> tuple:
        return (NOMINAL,)

    def nlp_input(self, builder, config, span):
        return NodeInput(config.model)

    def solve_cold(self, config, request, deadline):
        start, goal, leg = request.start, request.goal, request.leg
        return config, solve_min_effort(config, start, goal, leg=leg, deadline=deadline)

    def read_input(self, config, raw, cases, trajectories, start):
        nom = trajectories[0]
        t, a = nominal_accel(cases[0])
        setpoint = published_profile(config, piecewise_linear_accel(t, a), nom.r0[0], nom.dr0[0])
        return setpoint, fixed_foot_schedule(nom, setpoint, start[1])


def solve_min_effort(config, start, goal, leg=None, x0=None, deadline=None):
    """Minimum-effort step (a RawSolution) of config's model and nodes, of
    whichever method config is; from a given leg state if leg is set; x0
    seeds it (any minimum-effort solution has the same variable layout),
    else the passive bounce (seed.passive_seed)."""
    cfg = config.with_(method=MinEffort.name, fixed_start_leg=leg is not None)
    problem = ipopt.problem_for(cfg)
    if x0 is None:
        seed = passive_seed(cfg.model, start, goal, cfg.nodes)
        x0 = problem.fill_case(problem.zeros(), 0, seed)
    params = problem.params(start, goal, cfg.cases, leg=leg or FREE_LEG)
    return ipopt.solve(cfg, params, x0, deadline=deadline)


class NodeInput(NlpInput):
    """An acceleration variable at every node, linear between the nodes; the
    set point at each node integrated from it exactly."""

    def __init__(self, model):
        self.model = model

    def node_accel(self, b, phase):
        a = self.model.accel_max
        return b.var(f"{phase.prefix}_accel", (1, phase.n), -a, a)

    def midpoint_setpoint(self, b, phase, j):
        h = phase.spacing()
        sp, u = phase.setpoint, phase.accel
        pos, vel = node_interval_setpoint(sp[0, j], sp[1, j], u[0, j], u[0, j + 1], h, h / 2)
        return ca.vertcat(pos, vel)

    def constrain_phase(self, b, phase):
        """Exact set point for an acceleration linear between nodes."""
        h = phase.spacing()
        sp, u = phase.setpoint, phase.accel
        for j in range(phase.n - 1):
            pos, vel = node_interval_setpoint(sp[0, j], sp[1, j], u[0, j], u[0, j + 1], h, h)
            b.equal(sp[:, j + 1], ca.vertcat(pos, vel))

    def constrain_joins(self, b, case):
        d, s, a = (case.phases[k] for k in ("descent", "stance", "ascent"))
        for prev, nxt in ((d, s), (s, a)):
            b.equal(nxt.setpoint[:, 0], prev.setpoint[:, -1])
            b.equal(nxt.accel[0, 0], prev.accel[0, -1])

    def finish(self, b, config, nominal):
        b.cost += effort(nominal)
        node_limits(b, config.model, nominal)
        end = nominal.phases["ascent"].setpoint[:, -1]
        stop_in_range(b, config, end[0], end[1])
        return nominal.phases["descent"].setpoint[:, 0]


def effort(case):
    """Integral of r0''^2 over a case, exact for an acceleration linear between nodes."""
    total = 0
    for phase in case.phases.values():
        h = phase.spacing()
        u = phase.accel
        for j in range(phase.n - 1):
            total += h / 3 * (u[0, j] ** 2 + u[0, j] * u[0, j + 1] + u[0, j + 1] ** 2)
    return total


def node_limits(b, p, case) -> None:
    """r0 in its range between the nodes of an acceleration linear between
    them; |r0'| within its limit (where the model has one), with the margin
    accel_max h / 2 that covers the gaps."""
    for phase in case.phases.values():
        margin = sag(p.accel_max, phase.spacing())
        rate = p.rate_max - p.accel_max * phase.spacing() / 2
        for j in range(phase.n):
            r0 = phase.setpoint[0, j]
            b.constrain(r0 - (p.r0_min + margin), 0.0, np.inf)
            b.constrain((p.r0_max - margin) - r0, 0.0, np.inf)
            if p.rate_max > 0:
                dr0 = phase.setpoint[1, j]
                b.constrain(rate - dr0, 0.0, np.inf)
                b.constrain(rate + dr0, 0.0, np.inf)


def fixed_foot_schedule(nom: CaseTrajectory, setpoint: SetpointProfile, speed, n=120):
    """The paper's policy for the minimum-effort plan: the leg points at a fixed
    horizontal touchdown location. In descending flight x = V t whatever the
    ground height, so the policy is a function of time alone."""
    i = nom.phase.index(1) - 1  # the last node of descending flight
    foot_x = nom.x[i] + nom.r0[i] * math.sin(nom.theta)
    t_max = max(2.0 * nom.t_touchdown, nom.t_touchdown + 0.5)
    times = np.unique(np.concatenate([np.linspace(0.0, t_max, n), [nom.t_touchdown]]))
    r0, _, _ = setpoint.evaluate(times)
    s = np.clip((foot_x - speed * times) / r0, -0.99, 0.99)
    return TouchdownSchedule(times.tolist(), np.arcsin(s).tolist(), "linear")
