"""Plan methods (the method seam): each says what it adds to the NLP (its
input transcription), how a cold solve is seeded and run, its IPOPT options,
and how its plan is read out (base.PlanMethod). A new method is a module
here and an entry in METHODS; nothing outside this folder names a method."""

from __future__ import annotations

from .base import PlanMethod
from .min_effort import MinEffort
from .robust import Robust

METHODS = {m.name: m for m in (Robust(), MinEffort())}
METHOD_NAMES = tuple(METHODS)  # robust first: the default
# The fallbacks a request may name ("none": no stand-in), every method's in
# the order it offers them.
FALLBACK_NAMES = ("none",) + tuple(dict.fromkeys(f for m in METHODS.values() for f in m.fallbacks))


def method_of(name: str) -> PlanMethod:
    """The method of that name; ValueError for an unknown one."""
    try:
        return METHODS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown method {name!r}; use one of {METHOD_NAMES}") from None
