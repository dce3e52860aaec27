"""`aslip replay BAG`: every request a recorded closed loop made, asked again
of the planner core as configured now, and what changed, so a bag of last
week's run can gate a change.

A request is what the simulator asked at an apex: the apex_state (with the
leg state) published there and the step's goal (StepResult goal_height,
goal_speed). What was answered is the
set-point and touchdown trajectories published for that apex stamp, with
the step's StepResult (its code, solve time and ground offset). Both plans,
the recorded one rebuilt from its messages and the new one, are run by the
testing simulation on that step's ground, so their apex errors compare like
for like. Per step: the codes, the apex errors (leg units, to each plan's
own step goal), the solve times (before: the recorded answer's solve_time,
for a prepared answer its solve a step ahead; now: the whole call, every
solver built first), and the largest set-point difference [m] over the time
both plans cover. The robust NLP has no cost: two solves from different
starting points (a warm start in the node, a cold one here) may stop at
different feasible set points that both meet every case's goal, so a
set-point change gates identical behaviour only where the recording's plans
were solved cold for their requests (prepare_next false, no library).

Exit status 1 when a threshold is passed: a step solved before and not now
(always), a new apex error above --max-apex-error, a set-point difference
above --max-setpoint-change, a median solve-time ratio above
--max-solve-ratio; else 0.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..core.model import Units
from ..core.requests import ErrorCode, PlanningError, StepRequest
from ..core.simulate import apex_error, simulate
from ..tools.bag_report import BagContents, BagError, read_bag

DEFAULT_MAX_APEX_ERROR = 1e-3  # the project's aim [leg units]
SETPOINT_SAMPLES = 400


@dataclass
class ReplayRow:
    step: int
    stamp_ns: int
    offset_m: float  # the step's ground offset
    code_before: str
    code_now: str
    apex_error_before: float  # [leg units]; inf = a fall, nan = no plan
    apex_error_now: float
    solve_s_before: float
    solve_s_now: float
    setpoint_change_m: float  # largest |r0 now - r0 before| (nan: not both)


@dataclass
class Thresholds:
    max_apex_error: float = DEFAULT_MAX_APEX_ERROR
    max_setpoint_change: float = math.inf  # [m]
    max_solve_ratio: float = math.inf


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _latest_by_stamp(items) -> dict:
    out = {}
    for stamp, msg in items:
        out[stamp] = msg  # the last published for an apex is the one in force
    return out


def replay(contents: BagContents, settings, warm: bool = False) -> list:
    """A ReplayRow per recorded step (node.params PlannerSettings: the
    planner as configured now). warm: each solve starts from the solutions
    before it, as the node's does (its recent solutions and warm-up
    anchors); else cold, each request alone."""
    from aslip_planner_interfaces.srv import PlanStep

    from ..core.solve.planner import Planner
    from ..core.solve.sequence import StepBounds
    from ..node.convert import plan_from_messages

    # The codes by value, as StepResult.error_code carries them (PlanStep's constants).
    codes = {getattr(PlanStep.Response, name): name for name in ErrorCode.ALL}

    units: Units = settings.units
    config = settings.config
    planner = Planner(config)
    bounds = None if settings.step_bounds is None else StepBounds(*settings.step_bounds)
    # Every solver built before the first request, as the node's warm-up does:
    # the solve times are then solves, not builds.
    planner.prepare(config, leg_states=True, warm=warm)
    recent = planner.recent if warm else None
    states = dict(contents.apex_states)
    setpoints = _latest_by_stamp(contents.setpoints)
    touchdowns = _latest_by_stamp(contents.touchdowns)
    rows = []
    for s in contents.steps:
        stamp = _ns(s.header.stamp)
        if stamp not in states:
            continue  # the run ended between the step's messages
        apex = states[stamp]
        start = (units.from_si(apex.height, "length"), units.from_si(apex.speed, "speed"))
        goal = (units.from_si(s.goal_height, "length"), units.from_si(s.goal_speed, "speed"))
        leg = None
        if settings.plan_from_leg_state and math.isfinite(apex.leg_setpoint):
            leg = (
                units.from_si(apex.leg_setpoint, "length"),
                units.from_si(apex.leg_setpoint_rate, "speed"),
            )
        offset = units.from_si(s.ground_offset, "length")
        before = None
        if stamp in setpoints and stamp in touchdowns and s.reason != "planning_failed":
            step_goal = (
                units.from_si(s.planner.step_goal_height, "length"),
                units.from_si(s.planner.step_goal_speed, "speed"),
            )
            before = plan_from_messages(
                setpoints[stamp],
                touchdowns[stamp],
                units,
                start,
                step_goal,
                model=config.model.to_dict(),
                names=settings.names,
            )
        t0 = time.perf_counter()
        try:
            request = StepRequest(start, goal, leg)
            now, raw = planner.plan_request_raw(request, config, recent, bounds=bounds)
            code_now = ErrorCode.SUCCESS
            if recent is not None:
                recent.remember(raw, now.start, now.goal)
        except PlanningError as exc:
            now, code_now = None, exc.code
        wall = time.perf_counter() - t0
        rows.append(
            ReplayRow(
                step=int(s.step),
                stamp_ns=stamp,
                offset_m=float(s.ground_offset),
                code_before=codes.get(int(s.error_code), str(s.error_code)),
                code_now=code_now,
                apex_error_before=_error(before, offset),
                apex_error_now=_error(now, offset),
                solve_s_before=float(s.planner.solve_time) if before is not None else math.nan,
                solve_s_now=wall if now is not None else math.nan,
                setpoint_change_m=_setpoint_change(before, now, units),
            )
        )
    return rows


def _error(plan, offset: float) -> float:
    if plan is None:
        return math.nan
    return apex_error(simulate(plan, offset))


def _setpoint_change(before, now, units: Units) -> float:
    if before is None or now is None:
        return math.nan
    t_end = min(before.setpoint.t_end, now.setpoint.t_end)
    t = np.linspace(0.0, t_end, SETPOINT_SAMPLES)
    diff = np.abs(now.setpoint.evaluate(t)[0] - before.setpoint.evaluate(t)[0])
    return float(units.to_si(diff.max(), "length"))


def verdict(rows: list, limits: Thresholds) -> list:
    """What passed a threshold, one line each ([] = none)."""
    out = []
    for r in rows:
        if r.code_before == ErrorCode.SUCCESS and r.code_now != ErrorCode.SUCCESS:
            out.append(f"step {r.step}: solved before, {r.code_now} now")
        if r.code_now == ErrorCode.SUCCESS and not r.apex_error_now <= limits.max_apex_error:
            out.append(
                f"step {r.step}: apex error {r.apex_error_now:.2e} > {limits.max_apex_error:g}"
            )
        if r.setpoint_change_m > limits.max_setpoint_change:
            out.append(
                f"step {r.step}: set point moved {r.setpoint_change_m:.2e} m "
                f"> {limits.max_setpoint_change:g} m"
            )
    ratio = solve_ratio(rows)
    if ratio > limits.max_solve_ratio:
        out.append(f"median solve time ratio {ratio:.2f} > {limits.max_solve_ratio:g}")
    return out


def solve_ratio(rows: list) -> float:
    """Median of the per-step solve-time ratios now / before (nan: none)."""
    ratios = [
        r.solve_s_now / r.solve_s_before
        for r in rows
        if r.solve_s_before > 0 and math.isfinite(r.solve_s_now)
    ]
    return float(np.median(ratios)) if ratios else math.nan


def table(rows: list) -> str:
    lines = [
        "| step | ground [m] | code before | code now | apex error before | now "
        "| solve before [s] | now | set point moved [m] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.step} | {r.offset_m:+.3f} | {r.code_before} | {r.code_now} "
            f"| {r.apex_error_before:.1e} | {r.apex_error_now:.1e} "
            f"| {r.solve_s_before:.3f} | {r.solve_s_now:.3f} | {r.setpoint_change_m:.1e} |"
        )
    return "\n".join(lines)


def plot(rows: list, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [r.step for r in rows]
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
    for key, label in (("apex_error_before", "before"), ("apex_error_now", "now")):
        values = [min(getattr(r, key), 1.0) for r in rows]  # a fall drawn at 1
        axes[0].semilogy(steps, values, "o-", ms=3, label=label)
    axes[0].axhline(DEFAULT_MAX_APEX_ERROR, color="k", lw=0.6, ls=":")
    axes[0].set(ylabel="apex error [leg units]", title="replayed requests: before and now")
    axes[0].legend(fontsize=8)
    for key, label in (("solve_s_before", "before"), ("solve_s_now", "now")):
        axes[1].plot(steps, [getattr(r, key) for r in rows], "o-", ms=3, label=label)
    axes[1].set(ylabel="solve time [s]")
    axes[1].legend(fontsize=8)
    axes[2].semilogy(steps, [max(r.setpoint_change_m, 1e-12) for r in rows], "s-", ms=3)
    axes[2].set(xlabel="step", ylabel="set point moved [m]")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_replay(ns) -> int:
    from ..errors import CliError
    from ..node.params import PLANNER_PARAMETERS, settings_from

    try:
        contents = read_bag(ns.bag)
    except BagError as exc:
        raise CliError(str(exc)) from None
    values = {name: default for name, (default, _d) in PLANNER_PARAMETERS.items()}
    if ns.params_file:
        values.update(_params_file(ns.params_file))
    try:
        settings = settings_from(values)
    except ValueError as exc:
        raise CliError(f"planner parameters: {exc}") from None
    if not contents.steps:
        raise CliError(f"{ns.bag}: no sim/step_result messages to replay")
    print(f"replaying {len(contents.steps)} steps of {ns.bag} ...", flush=True)
    rows = replay(contents, settings, ns.warm)
    print(table(rows))
    print(f"median solve time ratio now / before: {solve_ratio(rows):.2f}")
    out = Path(ns.out or Path(ns.bag).with_name(Path(ns.bag).name + "_replay"))
    out.mkdir(parents=True, exist_ok=True)
    (out / "replay.json").write_text(json.dumps([asdict(r) for r in rows], indent=1))
    (out / "replay.md").write_text(table(rows) + "\n")
    plot(rows, out / "replay.png")
    limits = Thresholds(ns.max_apex_error, ns.max_setpoint_change, ns.max_solve_ratio)
    failed = verdict(rows, limits)
    for line in failed:
        print(f"PAST THRESHOLD: {line}")
    print(f"{'FAILED' if failed else 'passed'}: table, JSON and plot in {out}")
    return 1 if failed else 0


def _params_file(path) -> dict:
    """The planner's parameters in a params file (keys /** or any node name)."""
    import yaml

    from ..errors import CliError

    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise CliError(f"{path}: {exc}") from None
    values = {}
    for section in data.values():
        params = (section or {}).get("ros__parameters", {})
        values.update(_flatten(params))
    return values


def _flatten(params: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in params.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out
