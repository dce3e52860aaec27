"""The closed loop on mixed ground: steps and ramps (terrain "mixed") with
soft patches (the simulator's true ground stiffness, cycled per step), run
once per planner case set and summarised side by side.

Used by bench/mixed_ground.py (200 steps) and test_closed_loop.py (fewer).
Ground stiffness in leg units (m g/l0); 0 = rigid.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.model import ModelParams
from ..tools.closed_loop import run_closed_loop

# Soft patches among rigid ground: 10x, 2x and 5x the leg's stiffness.
SOFT_CYCLE = (0.0, 200.0, 0.0, 40.0, 0.0, 0.0, 100.0)
GROUND_DAMPING = ModelParams.damping  # the leg's
SOLVE_TIME_LIMIT_S = 60.0  # the planner's solve_time_limit
BUILD_ALLOWANCE_S = 240.0  # solvers built on first use (warm_up false)


def sim_params(steps: int, seed: int = 0) -> dict:
    return {
        "steps": steps,
        "terrain": "mixed",
        "terrain_args": [0.04, 4.0, 0.03],  # 4 cm steps, 4 m treads, 3 % ramps
        "bump_mode": "uniform",
        "bump_range": [-0.01, 0.01],
        "seed": seed,
        "ground_stiffness": list(SOFT_CYCLE),
        "ground_damping": GROUND_DAMPING,
    }


def run(
    out: Path,
    case_set: str,
    steps: int,
    domain=None,
    seed: int = 0,
    library=None,
    warm_up=True,
    method="robust",
):
    """The closed loop (clock waiting) with the planner's method on
    case_set; warm_up False: the solvers are built on first use (the
    combined set's warm-up, every solver, takes about a minute)."""
    # A cold solve of the combined set took up to 13 s (bench/compliant_ground.py),
    # more than the node's default per-solve limit; the simulation waits.
    planner = {"method": method, "case_set": case_set, "solve_time_limit": SOLVE_TIME_LIMIT_S}
    planner["warm_up"] = warm_up
    if library:
        planner["library"] = str(library)
    sim = sim_params(steps, seed)
    # The wait for an answer covers the planner's own limit on the solve and,
    # without warm-up, the build of the solvers the step needs first (20-30 s
    # for the combined set here; a slower machine took over 30 s more).
    sim["plan_timeout"] = SOLVE_TIME_LIMIT_S + BUILD_ALLOWANCE_S
    sim["reask_after"] = sim["plan_timeout"] / 2
    return run_closed_loop(
        Path(out), planner, sim, domain=domain, timeout=sim["plan_timeout"] * steps + 300
    )


def summary(steps: list) -> dict:
    """Falls, planning failures and apex errors (leg units with l0 = 1 m,
    g = 9.81: errors in m and m/s) on soft and on rigid steps."""
    done = [s for s in steps if s.success]

    def errors(soft: bool):
        sel = [s for s in done if (s.ground_stiffness is not None) == soft]
        return np.array([max(abs(s.apex_height_error_m), abs(s.apex_speed_error_mps)) for s in sel])

    soft, rigid = errors(True), errors(False)
    return {
        "steps": len(steps),
        "falls": sum(s.fell for s in steps),
        "planning_failures": sum(s.planning_failed for s in steps),
        "soft_steps": len(soft),
        "soft_median": float(np.median(soft)) if len(soft) else float("nan"),
        "soft_max": float(np.max(soft)) if len(soft) else float("nan"),
        "rigid_median": float(np.median(rigid)) if len(rigid) else float("nan"),
        "rigid_max": float(np.max(rigid)) if len(rigid) else float("nan"),
        "solve_median_s": float(np.median([s.solve_time_s for s in done])) if done else 0.0,
    }
