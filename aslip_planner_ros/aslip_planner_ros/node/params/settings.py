"""PlannerSettings: the planner node's parameters checked and turned into the
core's settings."""

import math
from dataclasses import dataclass

from ...core.clock import timing
from ...core.clock.prediction import Tolerance
from ...core.config import FALLBACKS, PlannerConfig
from ...core.model import Units
from ...core.options import config_from
from ...core.solve.sequence import StepBounds
from ..convert import APEX_FRAMES, DEFAULT_NAMES, TrajectoryNames
from .descriptors import (
    SI_NAMES,
    SI_OPTIONS,
    trajectory_names,
)
from .robot import base_model, robot_from
from .table import (
    ALIAS_PARAMETERS,
    PLANNER_PARAMETERS,
    RENAMED_PARAMETERS,
    is_set,
    parameter_values,
)


@dataclass(frozen=True)
class PlannerSettings:
    config: PlannerConfig
    units: Units
    apex_vz_tolerance: float
    library: str = ""
    time_budget: float = 0.0  # the parameter: 0 = descending flight, < 0 = none
    fallback: str = "none"
    library_learn: bool = False
    plan_from_leg_state: bool = True
    step_bounds: tuple | None = (0.15, 0.6)  # None: every goal is asked of one step
    prepare_next: bool = True
    prepare_ahead: int = 2  # steps kept prepared
    prediction_tolerance: Tolerance = Tolerance()  # nondimensional
    apex_frames: tuple = APEX_FRAMES  # frames a request's apexes may name
    names: TrajectoryNames = DEFAULT_NAMES  # the trajectories' joints and angle sign

    def budget_s(
        self, start_height: float, time_budget: float | None = None, leg=None
    ) -> float | None:
        """Seconds for a plan call from an apex at start_height [l0] with the
        actuator's leg = (r0, r0') (nondimensional, or None); time_budget (the
        request's) in place of the parameter when given."""
        value = self.time_budget if time_budget is None else time_budget
        check_time_budget(value)
        if value < 0:
            return None
        if value > 0:
            return value
        if leg is None:  # no plan in force: no touchdown to be late for
            return None
        config = self.config
        highest = max(0.0, *(-spec.drop for spec in config.cases))
        t = timing.earliest_touchdown(start_height, leg, highest, config.model)
        left = self.units.to_si(t, "time") - timing.TOUCHDOWN_MARGIN_S
        return max(left, timing.MIN_DEADLINE_S)


# The longest time budget taken [s]: one step lasts about a second, and a
# budget far beyond any solve is no budget (a negative value says so).
MAX_TIME_BUDGET_S = 3600.0


def check_time_budget(value: float) -> None:
    """ValueError unless value is a time budget the node can keep (finite, at
    most MAX_TIME_BUDGET_S; negative = none)."""
    if not math.isfinite(value) or value > MAX_TIME_BUDGET_S:
        raise ValueError(
            f"time_budget must be finite and at most {MAX_TIME_BUDGET_S:g} s "
            f"(negative: no limit), got {value}"
        )


def planner_settings(node) -> PlannerSettings:
    """Read the parameters into core settings; ValueError if they do not fit."""
    return settings_from(parameter_values(node))


def settings_from(g: dict) -> PlannerSettings:
    """Core settings from parameter values by name; ValueError if they do not
    fit (the check of every parameter update and of configure)."""
    renamed = sorted(name for name in RENAMED_PARAMETERS if is_set(g.get(name)))
    if renamed:
        raise ValueError(
            "; ".join(
                f"parameter {old} [{_OLD_UNITS[SI_OPTIONS[SI_NAMES[old]][1]]}] was replaced by "
                f"{SI_NAMES[old]} [{_SI_UNITS[SI_OPTIONS[SI_NAMES[old]][1]]}]: set that instead"
                for old in renamed
            )
        )
    robot = robot_from(g, {name: default for name, (default, _d) in PLANNER_PARAMETERS.items()})
    units = robot.units
    options = {k: v for k, v in g.items() if k not in ALIAS_PARAMETERS or is_set(v)}
    options.update(robot.options(base_model(g)))
    for name, (option, kind, _text) in SI_OPTIONS.items():
        options[option] = units.from_si(float(g[name]), kind)
    config = config_from(options)
    if not config.disturbances:
        # A request may ask for a robust plan whatever the method parameter says,
        # and one without its cases would be the nominal plan alone.
        raise ValueError("the robust case set is empty: give at least one ground offset")
    check_time_budget(float(g["time_budget"]))
    if g["fallback"] not in FALLBACKS:
        raise ValueError(f"fallback must be one of {FALLBACKS}, got {g['fallback']!r}")
    if g["library_learn"] and not g["library"]:
        raise ValueError("library_learn needs a library file (parameter library)")
    if len(g["step_bounds"]) != 2:
        raise ValueError(f"step_bounds must be [height, speed], got {list(g['step_bounds'])}")
    bounds = StepBounds(*(float(v) for v in g["step_bounds"]))
    bounds.validate()
    tol = [float(v) for v in g["prediction_tolerance"]]
    if len(tol) != 3 or not all(math.isfinite(v) and v >= 0 for v in tol):
        raise ValueError(
            "prediction_tolerance must be three finite numbers >= 0 [m, m/s, m], "
            f"got {list(g['prediction_tolerance'])}"
        )
    tolerance = Tolerance(
        units.from_si(tol[0], "length"),
        units.from_si(tol[1], "speed"),
        units.from_si(tol[2], "length"),
        units.from_si(tol[2], "speed"),
    )
    return PlannerSettings(
        config,
        units,
        float(g["apex_vz_tolerance"]),
        str(g["library"]),
        float(g["time_budget"]),
        str(g["fallback"]),
        bool(g["library_learn"]),
        bool(g["plan_from_leg_state"]),
        (bounds.height, bounds.speed) if g["multi_step"] else None,
        bool(g["prepare_next"]),
        int(g["prepare_ahead"]),
        tolerance,
        _frames(g["apex_frames"]),
        trajectory_names(g),
    )


_OLD_UNITS = {"force": "m g", "length": "l0"}
_SI_UNITS = {"force": "N", "length": "m"}


def _frames(values) -> tuple:
    frames = tuple(str(v) for v in values)
    if not frames:
        raise ValueError("apex_frames must name at least one frame ('' for none given)")
    return frames
