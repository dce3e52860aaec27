"""Disturbance cases of the robust plan, as data: the disturbance seam.

A case is one copy of the step that the shared input must carry from the start
apex to the goal apex. Its spec (CaseSpec) says how its world differs from the
estimate. Everything the NLP, the seeds and the structure keys need to know of
a case kind is answered here: its NLP parameters (CaseSpec.NLP_PARAMS and
nlp_values), where it starts in its own frame (start_in_frame, for numbers
and for the NLP's symbols alike), its ground (ground, compliant) and whether
it shares a touchdown with an earlier case (touchdown_twin). A new kind of
disturbance is a new field here, its entries in those, and its use in
simulate.simulate_case (the test); the NLP, the seeds and the study read it
through them.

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

    # The case's numbers as NLP parameters (problem.build_problem), in this
    # order; a rigid case's ground entries are 0 and unused.
    NLP_PARAMS = ("offset", "height_error", "speed_error", "ground_stiffness", "ground_damping")

    def nlp_values(self) -> list:
        """The values of NLP_PARAMS (a rigid ground's stiffness as 0)."""
        k = 0.0 if math.isinf(self.ground_stiffness) else self.ground_stiffness
        return [self.offset, self.height_error, self.speed_error, k, self.ground_damping]

    @staticmethod
    def start_in_frame(values, h0, v0) -> tuple:
        """(height, speed) of the start apex in the frame of the case whose
        NLP_PARAMS values maps (numbers or the NLP's symbols): above its own
        ground, with its apex error."""
        return h0 - values["offset"] + values["height_error"], v0 + values["speed_error"]

    def start(self, start) -> tuple:
        """The true start apex of this case in its own frame (start_in_frame)."""
        return self.start_in_frame(self.__dict__, float(start[0]), float(start[1]))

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
        return self.start((0.0, 0.0))[0]

    def validate(self) -> None:
        for name in ("offset", "height_error", "speed_error"):
            v = getattr(self, name)
            if not (math.isfinite(v) and abs(v) < 0.5):
                raise ValueError(f"case {name} {v!r} must be finite with |value| < 0.5")
        self.ground.validate()

    def close_to(self, other: CaseSpec, atol: float = 1e-9) -> bool:
        """Whether every field of the two cases agrees within atol (a rigid
        ground only with a rigid one)."""
        for name in self.__dataclass_fields__:
            a, b = getattr(self, name), getattr(other, name)
            if not (a == b or abs(a - b) <= atol):
                return False
        return True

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


def case_layout(cases) -> tuple:
    """What of the cases (CaseSpecs, nominal first) shapes the NLP: per case
    (compliant ground?, index of the first case of equal drop)."""
    return tuple((c.compliant, touchdown_twin(cases, i)) for i, c in enumerate(cases))


def own_touchdowns(cases) -> list:
    """Indices of the cases that touch down at a time of their own (each of
    the others shares an earlier case's touchdown: touchdown_twin)."""
    return [i for i in range(len(cases)) if touchdown_twin(cases, i) == i]


def touchdown_twin(cases, i: int) -> int:
    """The first case with case i's drop (CaseSpec.drop): both touch down at
    one time, so a schedule of the angle by time gives both one angle."""
    return next(j for j in range(i + 1) if abs(cases[j].drop - cases[i].drop) < 1e-12)
