"""Disturbance kinds (the disturbance seam): what a robust case may vary, one
module each, registered in one table (KINDS). A case (cases.CaseSpec) holds a
value for every parameter of every registered kind; the NLP, the seeds, the
simulation, the plan files and the labels read the kinds through the
functions here, so a new kind is a module of this folder and a line in
_BUILT_IN, or a register() call from outside the package (a test, a user's
own module). Which kinds make the named case sets is cases.case_set's.

The table's order is the order of the parameters in the NLP's vector and in
a case's file record; the values mappings the hooks take hold every
registered parameter (numbers, or the NLP's symbols).
"""

from __future__ import annotations

from contextlib import contextmanager

from ..model import Ground
from .apex_error import ApexError
from .base import DisturbanceKind, Param
from .ground_height import GroundHeight
from .ground_impedance import GroundImpedance

__all__ = ["DisturbanceKind", "Param", "KINDS", "register", "unregister", "registered"]

_BUILT_IN = (GroundHeight(), ApexError(), GroundImpedance())
KINDS: dict = {}  # name -> DisturbanceKind, in registration order
_PARAMS: dict = {}  # parameter name -> (Param, its kind)
_TABLE = {"version": 0}  # changes with the table: what cases derive from it is cached by it


def register(kind: DisturbanceKind) -> DisturbanceKind:
    """Add a kind to the table; ValueError where its name or one of its
    parameters' names is taken."""
    if not kind.name or kind.name in KINDS:
        raise ValueError(f"a disturbance kind needs a name of its own, got {kind.name!r}")
    names = [p.name for p in kind.params]
    taken = [n for n in names if n in _PARAMS or n.startswith("_")]
    if taken or len(set(names)) != len(names) or not names:
        raise ValueError(f"disturbance kind {kind.name!r}: parameter names {names} clash")
    KINDS[kind.name] = kind
    for p in kind.params:
        _PARAMS[p.name] = (p, kind)
    _TABLE["version"] += 1
    return kind


def unregister(name: str) -> None:
    kind = KINDS.pop(name)
    for p in kind.params:
        _PARAMS.pop(p.name, None)
    _TABLE["version"] += 1


@contextmanager
def registered(kind: DisturbanceKind):
    """The kind registered for the block, removed after it (tests)."""
    register(kind)
    try:
        yield kind
    finally:
        unregister(kind.name)


def version() -> int:
    """A number that changes whenever the table does."""
    return _TABLE["version"]


def param_names() -> tuple:
    """Every registered parameter's name, in the table's order (the NLP's)."""
    return tuple(_PARAMS)


def param(name: str) -> Param:
    """The registered parameter of that name; KeyError names the known ones."""
    try:
        return _PARAMS[name][0]
    except KeyError:
        raise KeyError(
            f"{name!r} is no parameter of a registered disturbance kind "
            f"(known: {', '.join(_PARAMS)})"
        ) from None


def kind_of(name: str) -> DisturbanceKind:
    """The kind a parameter belongs to."""
    param(name)
    return _PARAMS[name][1]


def defaults() -> dict:
    return {n: p.default for n, (p, _) in _PARAMS.items()}


def start_in_frame(values, h, v) -> tuple:
    """(height, speed) of a case's true start apex in its own frame, from the
    estimate (h, v): every kind's start in the table's order."""
    for kind in KINDS.values():
        h, v = kind.start(values, h, v)
    return h, v


def ground_of(values) -> Ground:
    """The ground under a case's foot (rigid unless a kind makes it not)."""
    ground = Ground()
    for kind in KINDS.values():
        ground = kind.ground(values, ground)
    return ground


def ground_height(values) -> float:
    return sum(kind.ground_height(values) for kind in KINDS.values())


def flight_key(values) -> tuple:
    return tuple(k for kind in KINDS.values() for k in kind.flight_key(values))


def nlp_values(values) -> list:
    """The values of param_names() in the NLP's parameter vector."""
    return [kind_of(n).nlp_value(n, values[n]) for n in _PARAMS]


def seed_case(model, values, case: dict) -> dict:
    for kind in KINDS.values():
        case = kind.seed_case(model, values, case)
    return case


def validate(values) -> None:
    for kind in KINDS.values():
        kind.validate(values)


def label(values) -> str:
    return ", ".join(t for t in (kind.label(values) for kind in KINDS.values()) if t)


for _kind in _BUILT_IN:
    register(_kind)
