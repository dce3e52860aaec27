"""Plan methods (the method seam): each says what it adds to the NLP (its
input transcription), how a cold solve is seeded and run, its IPOPT options,
its own settings (options_type, held by the config), the stand-ins it offers
and how its plan is read out (base.PlanMethod). A new method is a module
here and an entry in _BUILT_IN, or a register() call from outside the
package (a test, a user's module); nothing outside this folder names one."""

from __future__ import annotations

from contextlib import contextmanager

from .base import MethodOptions, PlanMethod
from .min_effort import MinEffort
from .robust import Robust
from .robust_feedback import RobustFeedback

_BUILT_IN = (Robust(), MinEffort(), RobustFeedback())
METHODS = {m.name: m for m in _BUILT_IN}  # name -> PlanMethod, every registered one
METHOD_NAMES = tuple(METHODS)  # the package's own, robust first: the default
# The fallbacks a request may name ("none": no stand-in), every method's in
# the order it offers them.
FALLBACK_NAMES = ("none",) + tuple(dict.fromkeys(f for m in METHODS.values() for f in m.fallbacks))

__all__ = ["METHODS", "METHOD_NAMES", "FALLBACK_NAMES", "MethodOptions", "PlanMethod"]


def method_of(name: str) -> PlanMethod:
    """The method of that name; ValueError for an unknown one."""
    try:
        return METHODS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown method {name!r}; use one of {method_names()}") from None


def method_names() -> tuple:
    """Every registered method's name, the package's first."""
    return tuple(METHODS)


def stored_method_names() -> tuple:
    """The registered methods a gait library stores: those whose plans are a
    set point and touchdown schedule alone (it keeps no stance feedback)."""
    return tuple(name for name, m in METHODS.items() if not m.plans_policy)


def register(method: PlanMethod) -> PlanMethod:
    """Add a method; ValueError where its name is taken, or where it offers
    a stand-in that is neither a method nor "library"."""
    if not method.name or method.name in METHODS:
        raise ValueError(f"a plan method needs a name of its own, got {method.name!r}")
    unknown = [f for f in method.fallbacks if f != "library" and f not in METHODS]
    if unknown:
        raise ValueError(f"method {method.name!r} offers unknown stand-ins {unknown}")
    METHODS[method.name] = method
    return method


def unregister(name: str) -> None:
    if name in METHOD_NAMES:
        raise ValueError(f"{name!r} is one of the package's methods")
    del METHODS[name]


@contextmanager
def registered(method: PlanMethod):
    """The method registered for the block, removed after it (tests)."""
    register(method)
    try:
        yield method
    finally:
        unregister(method.name)
