"""A long closed-loop run: the goal schedule, mixed terrain, the gait library
and the bag, with the figures a robot's integrator asks for (falls, planning
failures, apex errors, plan latency, memory of the planner and simulator).

Run by bench/soak.py (1,000 steps) and by a test (150 steps).

The run: start at apex 1.1 l0, 0.6 sqrt(g l0); the goal speed cycles through
SPEED_CYCLE (SEGMENT steps each: 0.6 -> 1.4 is beyond one step, so the planner
splits it); terrain.mixed (stairs of RISE m with TREAD m treads, ramps of
SLOPE), written to a profile file and read back as terrain "profile"; bumps
uniform in +-BUMP m on top; every DDS packet on loopback.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.model import Units
from ..tools.closed_loop import run_closed_loop
from ..world import terrain

SPEED_CYCLE = (0.6, 1.4, 0.6, 1.0)  # goal speeds [sqrt(g l0)]
SEGMENT = 25  # steps per goal
HEIGHT = 1.1  # goal and start apex height [l0]
RISE, TREAD, SLOPE, BUMP = 0.07, 4.0, 0.02, 0.01  # [m], [m], -, [m] (l0 = 1 m)
LIBRARY_HEIGHTS = (1.0, 1.1, 1.2)
LIBRARY_SPEEDS = (0.6, 0.8, 1.0, 1.2, 1.4)
SAMPLE_S = 1.0  # memory sampling period [s]
WARM_STEPS = 10  # memory "at start": after this many steps


@dataclass
class SoakFigures:
    steps: int
    falls: int
    planning_failures: int
    height_error_max: float  # [l0]
    speed_error_max: float  # [sqrt(g l0)]
    latency: dict  # median, p95, max [s]
    memory_mb: dict  # node -> (first sample, last sample) [MB]
    top_speed: float  # largest apex speed reached [sqrt(g l0)]
    split_steps: int  # steps whose plan was the first of a split (steps_to_goal > 1)
    warm: int  # steps solved from the library
    records: list = field(default_factory=list, repr=False)

    def lines(self) -> list:
        lat = self.latency
        out = [
            f"steps {self.steps}, falls {self.falls}, planning failures {self.planning_failures}",
            f"largest apex error: height {self.height_error_max:.2e} l0, "
            f"speed {self.speed_error_max:.2e} sqrt(g l0)",
            f"plan latency: median {lat['median']:.3f} s, p95 {lat['p95']:.3f} s, "
            f"max {lat['max']:.3f} s; {self.warm} of {self.steps} warm from the library",
            f"steps planned as the first of a split: {self.split_steps}; "
            f"top apex speed {self.top_speed:.3f} sqrt(g l0)",
        ]
        for name, (first, last) in self.memory_mb.items():
            growth = 100.0 * (last / first - 1.0) if first else math.nan
            out.append(f"memory {name}: {first:.1f} MB -> {last:.1f} MB ({growth:+.1f} %)")
        return out


def schedule(steps: int, units: Units) -> list:
    """The flat goal_schedule of the simulator node (SI)."""
    flat, k = [], 0
    while k < steps:
        v = SPEED_CYCLE[(k // SEGMENT) % len(SPEED_CYCLE)]
        flat += [float(SEGMENT), HEIGHT * units.leg_length, v * units.speed]
        k += SEGMENT
    return flat


def write_terrain(path: Path, steps: int) -> Path:
    profile = terrain.mixed(3.5 * steps + 20.0, RISE, TREAD, SLOPE)
    rows = "\n".join(f"{x:.6f} {h:.6f}" for x, h in zip(profile.x, profile.height))
    path.write_text("# x [m] height [m]: world.terrain.mixed\n" + rows + "\n")
    return path


def build_soak_library(
    path: Path, heights=LIBRARY_HEIGHTS, speeds=LIBRARY_SPEEDS, workers: int = 2
) -> Path:
    from ..core.config import PlannerConfig
    from .library_build import build_library, grid_points

    if path.exists():
        return path
    points = grid_points(heights, speeds, max_dheight=0.1, max_dspeed=0.4)
    return build_library(path, points, PlannerConfig(), workers=workers)


class MemoryWatch:
    """RSS of each node process (with its children: the planner's solver) every SAMPLE_S."""

    def __init__(self):
        self.samples = {}  # node -> [(wall time, MB)]
        self._stop = threading.Event()

    def __call__(self, procs: dict) -> None:
        import psutil

        handles = {name: psutil.Process(p.pid) for name, p in procs.items()}
        while not self._stop.is_set():
            for name, proc in handles.items():
                try:
                    family = [proc, *proc.children(recursive=True)]
                    rss = sum(p.memory_info().rss for p in family) / 1e6
                except psutil.Error:
                    continue
                self.samples.setdefault(name, []).append((time.time(), rss))
            self._stop.wait(SAMPLE_S)

    def stop(self) -> None:
        self._stop.set()

    def first_last(self, name: str, after: float, before: float) -> tuple:
        """(first, last) sample [MB] between the wall times after and before."""
        s = self.samples.get(name, [])
        within = [mb for t, mb in s if after <= t <= before]
        if not within:
            return math.nan, math.nan
        return within[0], within[-1]


def sim_params(out: Path, steps: int, seed: int = 0) -> dict:
    """The simulator's parameters of the soak's run (its terrain file written in out)."""
    units = Units()
    return {
        "steps": steps,
        "start_height": HEIGHT * units.leg_length,
        "start_speed": SPEED_CYCLE[0] * units.speed,
        "goal_mode": "schedule",
        "goal_schedule": schedule(steps, units),
        "terrain": "profile",
        "terrain_file": str(write_terrain(out / "terrain.txt", steps)),
        "bump_mode": "uniform",
        "bump_range": [-BUMP, BUMP],
        "seed": seed,
        "publish_rate": 100.0,
    }


def run_soak(out_dir, steps: int, library: Path, domain=None, seed: int = 0) -> SoakFigures:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sim = sim_params(out, steps, seed)
    watch = MemoryWatch()
    try:
        res = run_closed_loop(
            out / "run",
            {"library": str(library)},
            sim,
            domain=domain,
            timeout=60.0 + 5.0 * steps,
            while_running=watch,
        )
    finally:
        watch.stop()
    # Memory once WARM_STEPS steps are done (every solver built, library
    # loaded, the first plans made) and at the last step (not while the
    # nodes shut down).
    times = [r.wall_time for r in res.steps]
    after, before = (times[min(WARM_STEPS, len(times)) - 1], times[-1]) if times else (0, 0)
    nodes = ("planner_node", "simulator_node")
    memory = {name: watch.first_last(name, after, before) for name in nodes}
    return figures(res.steps, memory, Units())


def figures(records: list, memory: dict, units: Units) -> SoakFigures:
    ok = [r for r in records if r.success]
    unplanned = sum(r.planning_failed for r in records)
    he = [abs(r.apex_height_error_m) / units.leg_length for r in ok]
    ve = [abs(r.apex_speed_error_mps) / units.speed for r in ok]
    lat = np.array([r.latency_s for r in records if not r.planning_failed], float)
    latency = {
        "median": float(np.median(lat)) if lat.size else math.nan,
        "p95": float(np.percentile(lat, 95)) if lat.size else math.nan,
        "max": float(lat.max()) if lat.size else math.nan,
    }
    return SoakFigures(
        steps=len(records),
        falls=len(records) - len(ok) - unplanned,
        planning_failures=unplanned,
        height_error_max=max(he, default=math.nan),
        speed_error_max=max(ve, default=math.nan),
        latency=latency,
        memory_mb=memory,
        top_speed=max((r.apex_speed_mps / units.speed for r in ok), default=math.nan),
        split_steps=sum((r.steps_to_goal or 1) > 1 for r in ok),
        warm=sum(bool(r.warm) for r in ok),
        records=records,
    )
