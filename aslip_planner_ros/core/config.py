"""Planner settings: what the paper fixes, and every choice it leaves open."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

from .model import ModelParams
from .setpoint import LINKING_METHODS

METHODS = ("robust", "min_effort")
COLLOCATION_SCHEMES = ("trapezoidal", "hermite_simpson")
DEFAULT_OFFSETS = (0.10, 0.05, -0.05, -0.10)


@dataclass(frozen=True)
class PlannerConfig:
    """How a plan is transcribed and solved.

    offsets: ground-height errors of the robust disturbance cases [l0];
        positive = the ground is higher than expected (a step up).
    nodes: collocation nodes in (descending flight, stance, ascending flight).
    collocation: body dynamics in stance by the paper's trapezoidal rule or by
        Hermite-Simpson (flight is ballistic, which the trapezoidal rule
        integrates exactly, so flight always uses it).
    control_points: shared control points of the robust input, evenly spaced
        from the apex over span_margin times the longest case of the seed.
    robust_effort_weight: weight of the nominal case's effort in the robust
        problem (the paper uses none: a pure constraint-satisfaction problem).
    control_regularization: weight of the sum of squared shared control values
        in the robust problem (keeps IPOPT's KKT matrix regular).
    fixed_start_leg: start from a given leg state (r0, r0') instead of a free
        one that the nominal step must return to (periodic leg).
    quasi_newton_warm_iter: a robust warm start first runs IPOPT with an
        L-BFGS Hessian for at most this many iterations, then, if that has not
        converged, with the exact Hessian (0: exact Hessian only). The robust
        problem has no cost, so its multipliers, and with them the Lagrangian
        Hessian, are near zero at a solution: evaluating it buys little there.
    """

    method: str = "robust"
    offsets: tuple = DEFAULT_OFFSETS
    linking: str = "linear"
    nodes: tuple = (12, 24, 12)
    collocation: str = "hermite_simpson"
    control_points: int = 14
    span_margin: float = 1.25
    robust_effort_weight: float = 0.0
    control_regularization: float = 0.0
    fixed_start_leg: bool = False
    model: ModelParams = field(default_factory=ModelParams)
    quasi_newton_warm_iter: int = 10
    tol: float = 1e-9
    max_iter: int = 500
    max_wall_time: float = 30.0

    def validate(self) -> None:
        self.model.validate()
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r}; use one of {METHODS}")
        if self.linking not in LINKING_METHODS:
            raise ValueError(f"unknown linking {self.linking!r}; use one of {LINKING_METHODS}")
        if self.collocation not in COLLOCATION_SCHEMES:
            raise ValueError(
                f"unknown collocation {self.collocation!r}; use one of {COLLOCATION_SCHEMES}"
            )
        if len(self.nodes) != 3 or any(int(n) != n or n < 3 or n > 400 for n in self.nodes):
            raise ValueError(f"nodes must be three integers in [3, 400], got {self.nodes!r}")
        if not 3 <= self.control_points <= 200:
            raise ValueError(f"control_points must be in [3, 200], got {self.control_points}")
        for d in self.offsets:
            if not (math.isfinite(d) and abs(d) < 0.5):
                raise ValueError(f"disturbance offset {d!r} must be finite with |offset| < 0.5")
        if not (math.isfinite(self.span_margin) and 1.0 <= self.span_margin <= 3.0):
            raise ValueError(f"span_margin must be in [1, 3], got {self.span_margin}")
        if not 0 <= self.quasi_newton_warm_iter <= 1000:
            raise ValueError(
                f"quasi_newton_warm_iter must be in [0, 1000], got {self.quasi_newton_warm_iter}"
            )
        if not self.max_wall_time > 0:
            raise ValueError("max_wall_time must be positive")

    @property
    def cases(self) -> tuple:
        """Ground offsets of all cases, nominal first (only it for min_effort)."""
        if self.method == "min_effort":
            return (0.0,)
        rest = tuple(float(d) for d in self.offsets if abs(d) > 1e-12)
        return (0.0, *dict.fromkeys(rest))

    def with_(self, **changes) -> PlannerConfig:
        return replace(self, **changes)

    def structure_key(self) -> tuple:
        """Everything that changes the NLP's structure (offsets are parameters)."""
        return (
            self.method,
            len(self.cases),
            self.linking,
            tuple(self.nodes),
            self.collocation,
            self.control_points,
            self.robust_effort_weight,
            self.control_regularization,
            self.fixed_start_leg,
            self.model,
        )

    def solver_key(self) -> tuple:
        """The NLP's structure plus the IPOPT options set from the config."""
        return (
            *self.structure_key(),
            self.tol,
            self.max_iter,
            self.max_wall_time,
            self.quasi_newton_warm_iter,
        )

    def to_dict(self) -> dict:
        d = asdict(self)
        d["offsets"] = list(self.offsets)
        d["nodes"] = list(self.nodes)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> PlannerConfig:
        d = dict(d)
        d["model"] = ModelParams(**d.get("model", {}))
        d["offsets"] = tuple(d.get("offsets", DEFAULT_OFFSETS))
        d["nodes"] = tuple(d.get("nodes", (12, 24, 12)))
        return cls(**d)
