"""Planner node parameters: declarations with descriptors and ranges, and the
core settings they map to. Defaults match config/planner.yaml.
One module per part; every name is importable from here (params.X).
"""

from __future__ import annotations

from .descriptors import (  # noqa: F401
    NODE_DEFAULTS,
    SI_NAMES,
    SI_OPTIONS,
    TRAJECTORY_PARAMETERS,
    trajectory_names,
)
from .settings import (  # noqa: F401
    MAX_TIME_BUDGET_S,
    PlannerSettings,
    check_time_budget,
    planner_settings,
    settings_from,
)
from .table import (  # noqa: F401
    ALIAS_PARAMETERS,
    LIVE_PARAMETERS,
    NOT_SET,
    PLANNER_PARAMETERS,
    RENAMED_PARAMETERS,
    declare_planner_parameters,
    is_set,
    parameter_values,
)
