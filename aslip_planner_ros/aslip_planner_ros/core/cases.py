"""Disturbance cases of the robust plan, as data.

A case is one copy of the step that the shared input must carry from the start
apex to the goal apex. Its spec says how its world differs from the estimate;
a new kind of disturbance is a new field here plus its use in problem.py
(the NLP) and simulate.py (the test).

Units as in model.py (leg units). Nominal = CaseSpec(): rigid ground where
expected and an exact apex estimate; the robust problem's case 0.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from .model import Ground, ModelParams

# Names of the case sets the CLI and the nodes offer (see case_set).
CASE_SETS = ("height", "height+impedance", "all")
# The paper's ground-height cases [l0] (PlannerConfig's default disturbances).
HEIGHT_OFFSETS = (0.10, 0.05, -0.05, -0.10)


@dataclass(frozen=True)
class CaseSpec:
    """One disturbance case.

    offset: ground height error [l0], positive = higher than expected.
    ground_stiffness, ground_damping: the ground under the foot (model.Ground);
        inf = rigid.
    height_error, speed_error: the true start apex minus the estimate [l0],
        [sqrt(g l0)]; the case reaches the same goal apex from there.
    """

    offset: float = 0.0
    ground_stiffness: float = math.inf
    ground_damping: float = 0.0
    height_error: float = 0.0
    speed_error: float = 0.0

    @property
    def ground(self) -> Ground:
        return Ground(self.ground_stiffness, self.ground_damping)

    @property
    def compliant(self) -> bool:
        return not self.ground.rigid

    @property
    def drop(self) -> float:
        """Start apex height above this case's ground minus the estimate's.
        Flight to touchdown depends on it alone (the set point is shared), so
        cases of equal drop touch down at one time with one leg angle."""
        return self.height_error - self.offset

    def validate(self) -> None:
        for name in ("offset", "height_error", "speed_error"):
            v = getattr(self, name)
            if not (math.isfinite(v) and abs(v) < 0.5):
                raise ValueError(f"case {name} {v!r} must be finite with |value| < 0.5")
        self.ground.validate()

    def label(self) -> str:
        parts = [f"offset {self.offset:+.3f}"]
        if self.compliant:
            parts.append(f"ground k {self.ground_stiffness:g} b {self.ground_damping:g}")
        if self.height_error or self.speed_error:
            parts.append(f"apex error {self.height_error:+.3f} {self.speed_error:+.3f}")
        return ", ".join(parts)

    def to_dict(self) -> dict:
        d = asdict(self)
        # JSON has no infinity: a rigid ground is written as null.
        d["ground_stiffness"] = None if math.isinf(self.ground_stiffness) else self.ground_stiffness
        return d

    @classmethod
    def from_dict(cls, d: dict) -> CaseSpec:
        d = dict(d)
        k = d.get("ground_stiffness")
        d["ground_stiffness"] = math.inf if k is None else float(k)
        return cls(**d)


NOMINAL = CaseSpec()


def coerce(item) -> CaseSpec:
    """A CaseSpec from a spec, its dict, or a number (a ground offset alone)."""
    if isinstance(item, CaseSpec):
        return item
    if isinstance(item, dict):
        return CaseSpec.from_dict(item)
    return CaseSpec(offset=float(item))


def dedupe(specs) -> tuple:
    """Non-nominal cases in order, each once (the nominal one is always case 0)."""
    out = []
    for s in map(coerce, specs):
        if s != NOMINAL and s not in out:
            out.append(s)
    return tuple(out)


@dataclass(frozen=True)
class CaseSetOptions:
    """What the named case sets are built from (leg units).

    offsets [l0]: the paper's ground-height cases (all sets).
    ground_stiffness_ratios: soft-ground cases, ground stiffness as a multiple
        of the leg's (height+impedance, all), each at every soft_offsets.
    ground_damping_ratio: their ground damping as a multiple of the leg's.
    soft_offsets [l0]: ground offsets of the soft-ground cases.
    speed_errors [sqrt(g l0)]: start-speed errors (all). Start height errors
        need no cases of their own: one is a ground offset exactly (the
        simulation shows it), so the height cases cover it.
    """

    offsets: tuple = HEIGHT_OFFSETS
    ground_stiffness_ratios: tuple = (2.0, 10.0)
    ground_damping_ratio: float = 1.0
    soft_offsets: tuple = (0.0,)
    speed_errors: tuple = (0.02, -0.02)


def case_set(name: str, model: ModelParams, options: CaseSetOptions = CaseSetOptions()) -> tuple:
    """The disturbance cases (non-nominal) of a named set (CASE_SETS)."""
    if name not in CASE_SETS:
        raise ValueError(f"unknown case set {name!r}; use one of {CASE_SETS}")
    specs = [CaseSpec(offset=float(d)) for d in options.offsets]
    if name != "height":
        b = options.ground_damping_ratio * model.damping
        for ratio in options.ground_stiffness_ratios:
            if not (math.isfinite(ratio) and ratio > 0):
                raise ValueError(f"ground stiffness ratio must be positive, got {ratio!r}")
            k = ratio * model.stiffness
            specs += [CaseSpec(float(d), k, b) for d in options.soft_offsets]
    if name == "all":
        specs += [CaseSpec(speed_error=float(v)) for v in options.speed_errors]
    out = dedupe(specs)
    for spec in out:
        spec.validate()
    return out
