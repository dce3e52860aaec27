"""Disturbance cases of the robust plan, as data.

A case is one copy of the step that the shared input must carry from the start
apex to the goal apex. Its spec (CaseSpec) says how its world differs from the
estimate: a value for every parameter of every registered disturbance kind
(disturbances/, the disturbance seam: ground height, ground impedance,
start-apex error). Everything the NLP, the seeds, the simulation and the
structure keys need to know of a case is answered here, through the kinds:
its NLP parameters (nlp_params, nlp_values), where it starts in its own frame
(start_in_frame, for numbers and for the NLP's symbols alike), its ground
(ground, compliant), its seed (seed_case) and whether it shares a touchdown
with an earlier case (touchdown_twin). A new kind of disturbance is a module
in disturbances/; nothing here changes.

Units as in model.py (leg units). Nominal = CaseSpec(): every kind at its
default (rigid ground where expected, an exact apex estimate); the robust
problem's case 0.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from types import MappingProxyType

from . import disturbances as kinds
from .model import Ground, ModelParams

# Names of the case sets the CLI and the nodes offer (see case_set).
CASE_SETS = ("height", "height+impedance", "all")
# The paper's ground-height cases [l0] (PlannerConfig's default disturbances).
HEIGHT_OFFSETS = (0.10, 0.05, -0.05, -0.10)
# The order of CaseSpec's positional arguments (the fields it had before the
# kinds were registered); every parameter may be given by name.
POSITIONAL = ("offset", "ground_stiffness", "ground_damping", "height_error", "speed_error")


def nlp_params() -> tuple:
    """The names of a case's NLP parameters (problem.build_problem), in order:
    every registered kind's (disturbances.KINDS)."""
    return kinds.param_names()


class CaseSpec:
    """One disturbance case: a value for each registered kind's parameters
    (disturbances.KINDS), the kind's default where not given. Today's:

    offset: ground height error [l0], positive = higher than expected.
    ground_stiffness, ground_damping: the ground under the foot (model.Ground);
        inf = rigid.
    height_error, speed_error: the true start apex minus the estimate [l0],
        [sqrt(g l0)]; the case reaches the same goal apex from there.

    Immutable and hashable; equal where every value is (a value at its
    default counts as not given, so a case made before a kind was
    registered equals the same case with it).
    """

    __slots__ = ("_given",)

    def __init__(self, *args, **values):
        if len(args) > len(POSITIONAL):
            raise TypeError(f"CaseSpec takes at most {len(POSITIONAL)} positional values")
        for name, value in zip(POSITIONAL, args):
            if name in values:
                raise TypeError(f"CaseSpec got {name} twice")
            values[name] = value
        for name in values:
            try:
                kinds.param(name)
            except KeyError as err:
                raise TypeError(f"CaseSpec: {err.args[0]}") from None
        given = tuple(
            (n, float(values[n]))
            for n in kinds.param_names()
            if n in values and not float(values[n]) == kinds.param(n).default
        )
        object.__setattr__(self, "_given", given)

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            default = kinds.param(name).default
        except KeyError as err:
            raise AttributeError(err.args[0]) from None
        return dict(self._given).get(name, default)

    def __setattr__(self, name, value):
        raise AttributeError("CaseSpec is immutable")

    def __eq__(self, other):
        return isinstance(other, CaseSpec) and self._given == other._given

    def __hash__(self):
        return hash(self._given)

    def __reduce__(self):
        return (_from_given, (self._given,))

    def __repr__(self):
        return "CaseSpec(" + ", ".join(f"{n}={v!r}" for n, v in self._given) + ")"

    def values(self) -> dict:
        """Every registered parameter's value (the kinds' hooks take this)."""
        return dict(_derived(self._given, kinds.version()).values)

    def nlp_values(self) -> list:
        """The values of nlp_params() in the NLP (a rigid ground's stiffness as 0)."""
        return list(_derived(self._given, kinds.version()).nlp_values)

    @staticmethod
    def start_in_frame(values, h0, v0) -> tuple:
        """(height, speed) of the start apex in the frame of the case whose
        parameter values maps (numbers or the NLP's symbols): above its own
        ground, with its apex error (every kind's start hook)."""
        return kinds.start_in_frame(values, h0, v0)

    def start(self, start) -> tuple:
        """The true start apex of this case in its own frame (start_in_frame)."""
        values = _derived(self._given, kinds.version()).values
        return self.start_in_frame(values, float(start[0]), float(start[1]))

    @staticmethod
    def ground_in_frame(values) -> Ground:
        """The ground under the foot of the case whose parameter values maps
        (numbers or the NLP's symbols): every kind's ground hook."""
        return kinds.ground_of(values)

    @property
    def ground(self) -> Ground:
        return _derived(self._given, kinds.version()).ground

    @property
    def ground_height(self) -> float:
        """How much higher than expected this case's ground is [l0]."""
        return kinds.ground_height(self.values())

    @property
    def compliant(self) -> bool:
        return not self.ground.rigid

    @property
    def drop(self) -> float:
        """Start apex height above this case's ground minus the estimate's.
        Flight to touchdown depends on it alone (the set point is shared), so
        cases of equal drop touch down at one time with one leg angle."""
        return self.start((0.0, 0.0))[0]

    def touchdown_key(self) -> tuple:
        """What sets when and at which angle the case touches down: its drop
        and whatever else a kind says the flight depends on."""
        return _derived(self._given, kinds.version()).touchdown_key

    def seed_case(self, model: ModelParams, case: dict) -> dict:
        """A rigid-ground seed of a case (per-phase arrays) made fit for this
        one (a soft ground deflected statically under the seed's force)."""
        return kinds.seed_case(model, self.values(), case)

    def validate(self) -> None:
        kinds.validate(self.values())

    def close_to(self, other: CaseSpec, atol: float = 1e-9) -> bool:
        """Whether every value of the two cases agrees within atol (a rigid
        ground only with a rigid one)."""
        a, b = self.values(), other.values()
        return all(a[n] == b[n] or abs(a[n] - b[n]) <= atol for n in a)

    def label(self) -> str:
        return kinds.label(self.values())

    def to_dict(self) -> dict:
        """The parameters of every kind that writes them always or that this
        case sets (DisturbanceKind.always_written), JSON-safe (a rigid ground
        as null)."""
        values = self.values()
        return {
            p.name: kind.to_json(p.name, values[p.name])
            for kind in kinds.KINDS.values()
            if kind.always_written or kind.is_set(values)
            for p in kind.params
        }

    @classmethod
    def from_dict(cls, d: dict) -> CaseSpec:
        """The case of a to_dict record; ValueError for a parameter of no
        registered kind (a file written with a kind this process lacks)."""
        try:
            return cls(**{n: kinds.kind_of(n).from_json(n, v) for n, v in d.items()})
        except KeyError as err:
            raise ValueError(f"case {dict(d)!r}: {err.args[0]}") from None


def _from_given(given) -> CaseSpec:
    return CaseSpec(**dict(given))


@dataclass(frozen=True)
class _Derived:
    """What a case's values give through the kinds' hooks, computed once per
    case and table (the structure keys ask for it at every solver lookup)."""

    values: MappingProxyType
    nlp_values: tuple
    ground: Ground
    touchdown_key: tuple


@functools.lru_cache(maxsize=4096)
def _derived(given: tuple, version: int) -> _Derived:
    values = MappingProxyType({**kinds.defaults(), **dict(given)})
    drop = kinds.start_in_frame(values, 0.0, 0.0)[0]
    return _Derived(
        values,
        tuple(kinds.nlp_values(values)),
        kinds.ground_of(values),
        (drop, *kinds.flight_key(values)),
    )


NOMINAL = CaseSpec()


def coerce(item) -> CaseSpec:
    """A CaseSpec from a spec, its dict, or a number (a ground offset alone)."""
    if isinstance(item, CaseSpec):
        return item
    if isinstance(item, dict):
        return CaseSpec.from_dict(item)
    return CaseSpec(offset=float(item))


def parse_case(text: str) -> CaseSpec:
    """A case from "name=value,name=value" (the parameters of any registered
    kinds, e.g. "offset=0.02,ground_stiffness=40,ground_damping=0.89"; "inf"
    is a number), checked; ValueError that names the known parameters."""
    values = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        name, sep, value = item.partition("=")
        try:
            values[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"case {text!r}: {item!r} is not name=number") from None
        if not sep:
            raise ValueError(f"case {text!r}: {item!r} is not name=number")
    try:
        spec = CaseSpec(**values)
    except TypeError as err:
        raise ValueError(f"case {text!r}: {err}") from None
    spec.validate()
    return spec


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
    """What of the cases (CaseSpecs, nominal first) shapes the NLP: the
    parameters every case has (the registered kinds'), and per case
    (compliant ground?, index of the first case it shares a touchdown with)."""
    return _layout(tuple(cases), kinds.version())


@functools.lru_cache(maxsize=1024)
def _layout(cases: tuple, version: int) -> tuple:
    per_case = tuple((c.compliant, touchdown_twin(cases, i)) for i, c in enumerate(cases))
    return (nlp_params(), per_case)


def own_touchdowns(cases) -> list:
    """Indices of the cases that touch down at a time of their own (each of
    the others shares an earlier case's touchdown: touchdown_twin)."""
    return [i for i, (_, twin) in enumerate(case_layout(cases)[1]) if twin == i]


def touchdown_twin(cases, i: int) -> int:
    """The first case with case i's drop and flight (CaseSpec.touchdown_key):
    both touch down at one time, so a schedule of the angle by time gives
    both one angle."""
    key = cases[i].touchdown_key()
    return next(j for j in range(i + 1) if _same_touchdown(cases[j].touchdown_key(), key))


def _same_touchdown(a: tuple, b: tuple) -> bool:
    return len(a) == len(b) and all(abs(x - y) < 1e-12 for x, y in zip(a, b))
