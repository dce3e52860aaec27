"""The plan: one plain data structure, and its JSON file format.

Conventions (docs/cli.md, "Plan file"): nondimensional units; time in seconds of
sqrt(l0/g) since the starting apex; leg angles in radians from the downward
vertical, positive with the foot ahead of the body; heights above the ground of
the case; x in the world frame with the starting apex at x = 0.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import asdict, dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicHermiteSpline, CubicSpline, PchipInterpolator, PPoly

from .cases import CaseSpec
from .policy import FeedbackPolicy
from .setpoint import integrate_setpoint

# 2: the set point ends with its braking tail (plan_end says where the plan
# itself ends) and a plan may be a fallback. Version 1 files are still read:
# their set point holds its last velocity after the last break.
# 3: each case records its disturbance spec (cases.CaseSpec) and its ground
# deflection; the config's "offsets" became "disturbances". Files of versions
# 1 and 2 are read as ground-height cases on rigid ground.
# 4: the set point may hold the leg before the next apex (setpoint.hold_from,
# readout.apex_hold) and at rest just after the start (readout.start_hold).
# 5: a plan may carry a stance feedback policy (policy.FeedbackPolicy; null:
# open loop, as every file before).
FORMAT_VERSION = 5
READABLE_VERSIONS = (1, 2, 3, 4, 5)
# How a touchdown schedule goes between its samples: linear, monotone cubic
# (pchip) or a cubic spline with not-a-knot ends (spline).
TOUCHDOWN_INTERPOLATION = ("linear", "pchip", "spline")
# A set-point acceleration at or below this is rest [g]: what a profile rebuilt
# from published samples keeps of an exact zero.
REST_ACCEL = 1e-9


class PlanFileError(ValueError):
    """A plan file that cannot be read as a plan."""


@dataclass
class SetpointProfile:
    """r0''(t) as a piecewise polynomial, plus the leg state at t = 0.

    accel_coeffs[k][j] multiplies (t - breaks[j])^(order - k) on
    [breaks[j], breaks[j+1]] (scipy PPoly layout). Past the last break the
    set point keeps its final velocity (zero acceleration); a planner's plan
    brakes to rest before it (its tail, after plan_end), so it holds still.
    """

    breaks: list
    accel_coeffs: list
    r0_start: float
    dr0_start: float
    plan_end: float | None = None  # where the planned profile ends and its tail begins
    # Apex hold (readout.apex_hold): from here the set point brakes to rest before
    # the first case's apex and holds, so every case reaches its apex with the
    # leg state held_leg. None: no hold (the leg state at the apex differs per case).
    hold_from: float | None = None

    @cached_property
    def _polys(self):
        acc = PPoly(np.asarray(self.accel_coeffs, float), np.asarray(self.breaks, float))
        pos, vel = integrate_setpoint(acc, self.r0_start, self.dr0_start)
        return acc, vel, pos

    @property
    def t_end(self) -> float:
        return float(self.breaks[-1])

    @classmethod
    def from_samples(cls, t, r0, dr0) -> SetpointProfile:
        """The set point through samples of r0 and r0' at times t: the cubic
        Hermite spline through them (acceleration linear between samples).
        Exact for a plan's profile sampled at every break of its acceleration
        (a published set point), including where the acceleration jumps, and
        free of the drift of integrating sampled accelerations."""
        acc = CubicHermiteSpline(t, r0, dr0).derivative(2)
        coeffs = np.asarray(acc.c).tolist()
        return cls([float(v) for v in acc.x], coeffs, float(r0[0]), float(dr0[0]))

    @property
    def held_leg(self) -> tuple | None:
        """(r0, r0') at every apex of the plan's cases (and for good after
        the last break) when the profile holds the leg; else None."""
        if self.hold_from is None:
            return None
        r, _, _ = self.evaluate(self.t_end)
        return float(r), 0.0

    @property
    def rest_until(self) -> float:
        """How long from t = 0 the set point stays at its start state with
        r0' = 0 (readout.start_hold): 0 when it starts moving, inf when it
        never does. A plan that takes over from a leg held at that state
        before then takes over without a jump."""
        if self.dr0_start != 0.0:
            return 0.0
        coeffs = np.asarray(self.accel_coeffs, float)
        for j in range(coeffs.shape[1]):
            if np.abs(coeffs[:, j]).max() > REST_ACCEL:
                return float(self.breaks[j])
        return math.inf

    def evaluate(self, t):
        """(r0, r0', r0'') at times t (array or float)."""
        acc, vel, pos = self._polys
        t = np.asarray(t, float)
        te = self.t_end
        tc = np.clip(t, self.breaks[0], te)
        extra = np.maximum(t - te, 0.0)
        v = vel(tc)
        r = pos(tc) + v * extra
        a = np.where(t > te, 0.0, acc(tc))
        return r, v, a


@dataclass
class TouchdownSchedule:
    """Leg angle held at touchdown, as a function of time since the apex.

    Between samples: TOUCHDOWN_INTERPOLATION; outside them the first or last
    angle is held.
    """

    times: list
    angles: list
    interpolation: str = "linear"

    @cached_property
    def _curve(self):
        if self.interpolation == "spline":
            return CubicSpline(self.times, self.angles, bc_type="not-a-knot", extrapolate=False)
        return PchipInterpolator(self.times, self.angles, extrapolate=False)

    def angle(self, t):
        t = np.clip(np.asarray(t, float), self.times[0], self.times[-1])
        if self.interpolation != "linear" and len(self.times) > 1:
            return self._curve(t)
        return np.interp(t, self.times, self.angles)

    def rate(self, t):
        """d angle / dt [rad per sqrt(l0/g)]; 0 where the angle is held (before
        the first sample and from the last on). Linear: the mean of the slopes
        beside a sample (the schedule has a corner there)."""
        t = np.asarray(t, float)
        if len(self.times) < 2:
            return np.zeros_like(t)
        times = np.asarray(self.times, float)
        inside = (t > times[0]) & (t < times[-1])
        tc = np.clip(t, times[0], times[-1])
        if self.interpolation != "linear":
            d = self._curve.derivative()(tc)
        else:
            slopes = np.diff(self.angles) / np.diff(times)
            at = np.concatenate([[slopes[0]], 0.5 * (slopes[1:] + slopes[:-1]), [slopes[-1]]])
            k = np.clip(np.searchsorted(times, tc, side="right") - 1, 0, len(slopes) - 1)
            d = np.where(np.isin(tc, times), np.interp(tc, times, at), slopes[k])
        return np.where(inside, d, 0.0)


@dataclass
class CaseTrajectory:
    """One optimised case: node samples, phases marked by phase index 0, 1, 2;
    spec is its cases.CaseSpec as a dict, deflection the ground's (0 where rigid)."""

    offset: float
    theta: float
    t_touchdown: float
    t_liftoff: float
    duration: float
    time: list
    phase: list
    x: list
    y: list
    vx: list
    vy: list
    r0: list
    dr0: list
    accel: list
    force: list
    deflection: list = field(default_factory=list)
    spec: dict = field(default_factory=dict)

    def __post_init__(self):
        if not self.spec:  # written before version 3: a ground offset alone
            self.spec = CaseSpec(offset=float(self.offset)).to_dict()
        if not self.deflection:
            self.deflection = [0.0] * len(self.time)

    @property
    def case(self) -> CaseSpec:
        return CaseSpec.from_dict(self.spec)


@dataclass
class SolverStats:
    success: bool
    status: str
    iterations: int
    wall_time: float
    constraint_violation: float
    objective: float
    linking_residual: float = 0.0
    warm_start: bool = False
    hessian: str = "exact"  # or "lbfgs": the Hessian of the solve that converged


@dataclass
class Plan:
    method: str
    start: tuple  # (apex height, forward speed)
    goal: tuple
    setpoint: SetpointProfile
    touchdown: TouchdownSchedule
    cases: list = field(default_factory=list)
    solver: SolverStats | None = None
    config: dict = field(default_factory=dict)
    # "" for the plan asked for; else what stood in for it: "min_effort" or "library"
    fallback: str = ""
    # "free": the step chose its leg state at the start apex; "given": it starts
    # from the one asked for (continuity); "reset": one was asked for, but no
    # plan started from it, so this one starts from a free leg (the leg jumps).
    start_leg: str = "free"
    # gait figures (core.gait.METRICS): {"worst": {...}, "cases": [{...}, ...]}
    gait: dict = field(default_factory=dict)
    # Goals beyond one step (core.solve.sequence): this plan is the first of
    # steps_to_goal steps towards final_goal (None: goal itself).
    steps_to_goal: int = 1
    final_goal: tuple | None = None
    # The stance feedback on the leg's own sensing (policy.py), added to the
    # set point (then its feed-forward); None: the set point alone.
    policy: FeedbackPolicy | None = None

    @property
    def nominal(self) -> CaseTrajectory:
        return self.cases[0]

    @property
    def robust(self) -> bool:
        """Whether the plan carries disturbance cases (and is not a stand-in)."""
        return not self.fallback and len(self.cases) > 1

    def goal_errors(self) -> list:
        """Per case, (height, speed) at its end apex minus the goal: 0 to the
        solver's tolerance, except for cases met as closely as the input allows
        (those that touch down with another case, problem._apex_conditions)."""
        h1, v1 = self.goal
        return [(c.y[-1] - h1, c.vx[-1] - v1) for c in self.cases]

    def to_dict(self) -> dict:
        d = {
            "format_version": FORMAT_VERSION,
            "method": self.method,
            "start": _apex(self.start),
            "goal": _apex(self.goal),
            "setpoint": _public(self.setpoint),
            "touchdown": _public(self.touchdown),
            "cases": [_case_dict(c) for c in self.cases],
            "solver": asdict(self.solver) if self.solver else None,
            "config": self.config,
            "fallback": self.fallback,
            "start_leg": self.start_leg,
            "gait": self.gait,
            "steps_to_goal": self.steps_to_goal,
            "final_goal": _apex(self.final_goal or self.goal),
            "policy": self.policy.to_dict() if self.policy else None,
        }
        return d

    @classmethod
    def from_dict(cls, d: dict) -> Plan:
        try:
            if d.get("format_version") not in READABLE_VERSIONS:
                raise PlanFileError(f"unsupported plan format_version {d.get('format_version')!r}")
            sp = SetpointProfile(**d["setpoint"])
            td = TouchdownSchedule(**d["touchdown"])
            plan = cls(
                method=d["method"],
                start=_read_apex(d["start"]),
                goal=_read_apex(d["goal"]),
                setpoint=sp,
                touchdown=td,
                cases=[CaseTrajectory(**c) for c in d.get("cases", [])],
                solver=SolverStats(**d["solver"]) if d.get("solver") else None,
                config=d.get("config", {}),
                fallback=str(d.get("fallback", "")),
                start_leg=str(d.get("start_leg", "free")),
                gait=dict(d.get("gait") or {}),
                steps_to_goal=int(d.get("steps_to_goal", 1)),
                final_goal=_read_apex(d["final_goal"]) if d.get("final_goal") else None,
                policy=FeedbackPolicy.from_dict(d["policy"]) if d.get("policy") else None,
            )
        except PlanFileError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise PlanFileError(f"malformed plan: {type(exc).__name__}: {exc}") from None
        plan.check()
        return plan

    def check(self) -> None:
        """Structural sanity of a plan read from outside."""
        sp, td = self.setpoint, self.touchdown
        breaks = np.asarray(sp.breaks, float)
        coeffs = np.asarray(sp.accel_coeffs, float)
        if breaks.ndim != 1 or len(breaks) < 2 or np.any(np.diff(breaks) <= 0):
            raise PlanFileError("malformed plan: setpoint.breaks must increase strictly")
        if coeffs.ndim != 2 or coeffs.shape[1] != len(breaks) - 1:
            raise PlanFileError("malformed plan: setpoint.accel_coeffs has the wrong shape")
        numbers = [breaks, coeffs, [sp.r0_start, sp.dr0_start], td.times, td.angles]
        numbers += [list(self.start), list(self.goal), list(self.final_goal or self.goal)]
        if not all(np.all(np.isfinite(np.asarray(v, float))) for v in numbers):
            raise PlanFileError("malformed plan: non-finite number")
        if len(td.times) != len(td.angles) or not td.times:
            raise PlanFileError("malformed plan: touchdown times and angles differ in length")
        if np.any(np.diff(td.times) <= 0):
            raise PlanFileError("malformed plan: touchdown.times must increase strictly")
        if td.interpolation not in TOUCHDOWN_INTERPOLATION:
            raise PlanFileError(f"malformed plan: touchdown.interpolation {td.interpolation!r}")
        if any(abs(a) >= math.pi / 2 for a in td.angles):
            raise PlanFileError("malformed plan: touchdown angle beyond +-pi/2")

    def save(self, path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1))

    @classmethod
    def load(cls, path) -> Plan:
        try:
            text = Path(path).read_text()
        except OSError as exc:
            raise PlanFileError(f"cannot read plan file {path}: {exc.strerror}") from None
        try:
            d = json.loads(text)
        except json.JSONDecodeError as exc:
            raise PlanFileError(f"plan file {path} is not JSON: {exc}") from None
        if not isinstance(d, dict):
            raise PlanFileError(f"plan file {path} does not hold a JSON object")
        return cls.from_dict(d)


def _apex(apex) -> dict:
    return {"height": apex[0], "speed": apex[1]}


def _read_apex(d: dict) -> tuple:
    return float(d["height"]), float(d["speed"])


def _case_dict(case: CaseTrajectory) -> dict:
    """asdict(case), with its lists copied one level down: dataclasses.asdict
    walks every number (2.4 of the 2.7 ms of a 5-case plan's to_dict, which
    every answer from the solver process pays)."""
    d = {}
    for k, v in case.__dict__.items():
        if isinstance(v, list):
            v = list(v)
        elif isinstance(v, dict):
            v = copy.deepcopy(v)
        d[k] = v
    return d


def _public(obj) -> dict:
    return {k: v for k, v in obj.__dict__.items() if not k.startswith("_")}
