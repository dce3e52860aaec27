"""Read a closed-loop bag back: per-step apex errors, falls, plan solve times,
and a PNG of the run. Uses only `rosbags` (no ROS install needed): the bag
holds the definitions of every type in it, this package's StepResult too."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore


class BagError(ValueError):
    pass


@dataclass
class BagContents:
    topics: dict  # topic -> message count
    steps: list = field(default_factory=list)  # StepResult messages from /sim/step_result
    setpoints: list = field(default_factory=list)  # (stamp_ns, msg)
    touchdowns: list = field(default_factory=list)
    policies: list = field(default_factory=list)  # (stamp_ns, SetpointPolicy)
    apex_states: list = field(default_factory=list)
    goals: list = field(default_factory=list)
    odom: list = field(default_factory=list)  # (t, x, z)


def _stamp(msg) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


# The loop's topics as its nodes name them (relative: a bag of a loop run
# under a namespace holds /NS/apex_state, ...).
LOOP_TOPICS = (
    "sim/step_result",
    "sim/odom",
    "sim/joint_states",
    "setpoint_trajectory",
    "touchdown_schedule",
    "setpoint_policy",
    "prepared_step",
    "apex_state",
    "goal",
)


def loop_topic(topic: str) -> str:
    """The loop's relative name of a recorded topic ("/robot1/apex_state" ->
    "apex_state"), or the topic as recorded where it is none of them."""
    for name in LOOP_TOPICS:  # longest first where one ends another ("sim/odom")
        if topic == "/" + name or topic.endswith("/" + name):
            return name
    return topic


def read_bag(path) -> BagContents:
    path = Path(path)
    if not (path / "metadata.yaml").exists():
        raise BagError(f"{path} is not a rosbag2 directory (no metadata.yaml)")
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([path], default_typestore=store) as reader:
        out = BagContents(topics={c.topic: c.msgcount for c in reader.connections})
        for conn, _t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            topic = loop_topic(conn.topic)
            if topic == "sim/step_result":
                out.steps.append(msg)
            elif topic == "setpoint_trajectory":
                out.setpoints.append((_stamp(msg), msg))
            elif topic == "touchdown_schedule":
                out.touchdowns.append((_stamp(msg), msg))
            elif topic == "setpoint_policy":
                out.policies.append((_stamp(msg), msg))
            elif topic == "apex_state":
                out.apex_states.append((_stamp(msg), msg))
            elif topic == "goal":
                out.goals.append((_stamp(msg), msg))
            elif topic == "sim/odom":
                p = msg.pose.pose.position
                out.odom.append((_stamp(msg) * 1e-9, p.x, p.z))
    out.steps.sort(key=lambda s: s.step)
    return out


def step_rows(contents: BagContents) -> list:
    rows = []
    for s in contents.steps:
        planned = s.reason != "planning_failed"
        rows.append(
            {
                "step": int(s.step),
                "offset_m": s.ground_offset,
                "success": bool(s.success),
                "reason": s.reason,
                "apex_height_error_m": s.apex_height_error,
                "apex_speed_error_mps": s.apex_speed_error,
                "solve_time_s": s.planner.solve_time if planned else math.nan,
                "latency_s": s.latency,
                "warm": str(s.planner.warm_start).lower() if planned else "-",
                "ground_m": _field(s, "ground_height"),
                "apex_speed_mps": s.apex_speed,
                "goal_speed_mps": _field(s, "goal_speed"),
                "steps_to_goal": int(_field(s.planner, "steps_to_goal", 0)),
                "peak_leg_force_N": _field(s, "peak_leg_force"),
                "min_leg_length_m": _field(s, "min_leg_length"),
            }
        )
    return rows


def setpoint_profile(msg):
    """A published set point (JointTrajectory) as the simulator rebuilds it
    (SI; SetpointProfile.from_samples)."""
    from ..core.plan import SetpointProfile

    pts = msg.points
    t = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in pts])
    r0 = np.array([p.positions[0] for p in pts])
    dr0 = np.array([p.velocities[0] for p in pts])
    return SetpointProfile.from_samples(t, r0, dr0)


def setpoint_jumps(contents: BagContents) -> np.ndarray:
    """|change| of the set point [m] and its rate [m/s] at each re-plan: each
    plan's start against the plan before it, evaluated at the new apex time."""
    plans = sorted(contents.setpoints, key=lambda sm: sm[0])
    jumps = []
    for (t0, before), (t1, after) in zip(plans, plans[1:]):
        r, v, _ = setpoint_profile(before).evaluate((t1 - t0) * 1e-9)
        first = after.points[0]
        jumps.append((abs(float(r) - first.positions[0]), abs(float(v) - first.velocities[0])))
    return np.array(jumps).reshape(-1, 2)


def jump_line(contents: BagContents) -> str:
    jumps = setpoint_jumps(contents)
    if not len(jumps):
        return "set-point jumps: fewer than two plans"
    dr, dv = jumps.max(axis=0)
    return f"largest set-point jump at a re-plan: {dr:.1e} m, {dv:.1e} m/s ({len(jumps)} re-plans)"


def summary_rows(steps: list) -> list:
    """The same rows from the simulator's own record (step_record.StepRecord
    of its summary file)."""
    return [
        {
            "step": int(s.step),
            "offset_m": s.offset_m,
            "success": bool(s.success),
            "reason": s.reason,
            "apex_height_error_m": _or_nan(s.apex_height_error_m),
            "apex_speed_error_mps": _or_nan(s.apex_speed_error_mps),
            "solve_time_s": _or_nan(s.solve_time_s),
            "latency_s": _or_nan(s.latency_s),
            "warm": "-" if s.warm is None else str(s.warm).lower(),
            "ground_m": _or_nan(s.ground_m),
            "apex_speed_mps": _or_nan(s.apex_speed_mps),
            "goal_speed_mps": _or_nan(s.goal_speed_mps),
            "steps_to_goal": int(s.steps_to_goal or 0),
            "peak_leg_force_N": _or_nan(s.peak_leg_force_N),
            "min_leg_length_m": _or_nan(s.min_leg_length_m),
            "source": s.source or "-",
            "late": "late" if s.late else "",
        }
        for s in steps
    ]


def clocked_summary(steps: list) -> dict:
    """Figures of a clocked run from the simulator's record (steps after the
    first, which is planned before the robot sets off): late steps, steps with
    no new plan (running the planner's prepared step, or holding the plan in
    force), the latency at the apex, answers by source, set-point jumps
    (all, and those of answers not flagged: prepared or planned with the leg
    state given), apex errors of the steps that reached an apex."""
    clocked = [s for s in steps if s.clocked and s.step > 0]
    lat = np.array([s.latency_s for s in clocked if s.latency_s is not None], float)
    lat = lat[np.isfinite(lat)]
    jumps = [abs(s.setpoint_jump_m or 0.0) for s in clocked]
    prepared = [s for s in clocked if s.source == "prepared" and s.start_leg == "given"]
    after_rest = [s for s in prepared if not s.in_rest()]
    unflagged = [abs(s.setpoint_jump_m or 0.0) for s in prepared if s.in_rest()]
    # Handovers where the set point in force had left the new plan's: taken
    # over by a join (join_handover) or at once, and those whose set-point
    # acceleration broke the actuator's limit (a jump does).
    apart = [s for s in clocked if abs(s.setpoint_jump_m or 0.0) > 1e-6]
    joined = [s for s in apart if (s.join_duration_s or 0.0) > 0.0]
    ok = [s for s in steps if s.success and s.apex_height_error_m is not None]
    sources = {}
    for s in clocked:
        sources[s.source or "none"] = sources.get(s.source or "none", 0) + 1

    # The planner node's own time on each call, and what the call took
    # beyond it (transport and the robot's side).
    both = [(_or_nan(s.latency_s), _or_nan(s.planner_latency_s)) for s in clocked]
    both = [(call, own) for call, own in both if math.isfinite(call + own)]
    node = np.array([own for _, own in both], float)
    outside = np.array([call - own for call, own in both], float)

    def q(p):
        return float(np.percentile(lat, p)) if lat.size else math.nan

    return {
        "steps": len(steps),
        "clocked_steps": len(clocked),
        "late": sum(bool(s.late) for s in clocked),
        "no_plan": sum(bool(s.planning_error) for s in clocked),
        "ran_prepared": sum(bool(s.ran_prepared) for s in clocked),
        "no_plan_prepared": sum(bool(s.planning_error and s.ran_prepared) for s in clocked),
        "no_plan_held": sum(bool(s.planning_error) and not s.ran_prepared for s in clocked),
        "falls": sum(s.fell for s in steps),
        "latency_median_s": q(50),
        "latency_p95_s": q(95),
        "latency_max_s": float(lat.max()) if lat.size else math.nan,
        "node_latency_median_s": float(np.median(node)) if node.size else math.nan,
        "outside_latency_median_s": float(np.median(outside)) if outside.size else math.nan,
        "sources": sources,
        "largest_jump_m": max(jumps, default=0.0),
        "largest_unflagged_jump_m": max(unflagged, default=0.0),
        "prepared_after_rest": len(after_rest),
        "handovers_apart": len(apart),
        "handovers_joined": len(joined),
        "handovers_over_limit": sum(not s.join_within_limit for s in apart),
        "largest_join_accel_mps2": max((s.join_peak_accel_mps2 for s in joined), default=0.0),
        "largest_height_error_m": max((abs(s.apex_height_error_m) for s in ok), default=math.nan),
        "largest_speed_error_mps": max((abs(s.apex_speed_error_mps) for s in ok), default=math.nan),
        **goal_delays(steps),
    }


# Within this of its goal a goal counts as met (goal_delays): 1e-3 of the
# default robot's l0 = 1 m and sqrt(g l0) = 3.13 m/s [m, m/s].
GOAL_MET_SI = (1e-3, 1e-3 * math.sqrt(9.81))


def goal_delays(steps: list, tol=GOAL_MET_SI) -> dict:
    """How many steps each goal took to be met: for every run of steps with
    the same goal asked for, the steps from its first one to the first whose
    apex is within tol of it [m, m/s] (1: met by its own first step). Goals
    changed before they were met (a split goal needs two steps or more, and a
    robot that holds an old goal while the new one is solved is behind) are
    counted apart."""
    delays, unmet, k = [], 0, 0
    while k < len(steps):
        goal = (steps[k].goal_height_m, steps[k].goal_speed_mps)
        j = k
        while j < len(steps) and (steps[j].goal_height_m, steps[j].goal_speed_mps) == goal:
            j += 1
        met = next(
            (
                i - k + 1
                for i in range(k, j)
                if steps[i].apex_height_m is not None
                and abs(steps[i].apex_height_m - goal[0]) <= tol[0]
                and abs(steps[i].apex_speed_mps - goal[1]) <= tol[1]
            ),
            None,
        )
        if met is None:
            unmet += 1
        else:
            delays.append(met)
        k = j
    return {
        "goals": len(delays) + unmet,
        "goals_met": len(delays),
        "goal_delay_median": float(np.median(delays)) if delays else math.nan,
        "goal_delay_max": max(delays, default=0),
    }


def clocked_line(c: dict) -> str:
    sources = ", ".join(f"{k} {v}" for k, v in sorted(c["sources"].items()))
    return (
        f"clocked: {c['late']} late of {c['clocked_steps']} steps after the first "
        f"({c['no_plan']} without a new plan: {c['no_plan_prepared']} ran the prepared step, "
        f"{c['no_plan_held']} held the plan in force), latency at the apex median "
        f"{1e3 * c['latency_median_s']:.1f} ms, p95 {1e3 * c['latency_p95_s']:.1f} ms, "
        f"max {1e3 * c['latency_max_s']:.1f} ms; answers: {sources}; largest set-point "
        f"jump at a handover {c['largest_jump_m']:.1e} m ({c['handovers_joined']} of "
        f"{c['handovers_apart']} such handovers joined, {c['handovers_over_limit']} over the "
        f"acceleration limit, largest join acceleration {c['largest_join_accel_mps2']:.1f} "
        f"m/s^2); prepared answers in force after their plan's rest: {c['prepared_after_rest']}"
    )


def _field(msg, name: str, default=math.nan):
    """A field that bags recorded before it existed do not have."""
    return getattr(msg, name, default)


def _or_nan(value) -> float:
    return math.nan if value is None else float(value)


def format_rows(rows) -> str:
    head = (
        f"{'step':>4} {'ground [m]':>10} {'offset [m]':>10} {'goal v':>6} {'n':>2} "
        f"{'result':<16} {'height err [m]':>14} {'speed err [m/s]':>15} {'force [N]':>9} "
        f"{'leg [m]':>7} {'solve [s]':>9} {'latency [s]':>11} {'warm':>5} {'source':>9} "
        f"{'late':>4}"
    )
    lines = [head]
    for r in rows:
        lines.append(
            f"{r['step']:>4} {r['ground_m']:>+10.3f} {r['offset_m']:>+10.4f} "
            f"{r['goal_speed_mps']:>6.2f} {r['steps_to_goal']:>2} {r['reason']:<16} "
            f"{r['apex_height_error_m']:>+14.2e} {r['apex_speed_error_mps']:>+15.2e} "
            f"{r['peak_leg_force_N']:>9.1f} {r['min_leg_length_m']:>7.3f} "
            f"{r['solve_time_s']:>9.3f} {r['latency_s']:>11.3f} {r['warm']:>5} "
            f"{r.get('source', '-'):>9} {r.get('late', ''):>4}"
        )
    ok = [r for r in rows if r["success"]]
    unplanned = sum(r["reason"] == "planning_failed" for r in rows)
    falls = len(rows) - len(ok) - unplanned
    if ok:
        he = max(abs(r["apex_height_error_m"]) for r in ok)
        ve = max(abs(r["apex_speed_error_mps"]) for r in ok)
        st = np.nanmedian([r["solve_time_s"] for r in ok])
        force = np.nanmax([r["peak_leg_force_N"] for r in ok])
        leg = np.nanmin([r["min_leg_length_m"] for r in ok])
        lines.append(f"peak leg force {force:.1f} N, shortest leg {leg:.3f} m (simulated stances)")
        lines.append(
            f"steps {len(rows)}, falls {falls}, planning failures {unplanned}, "
            f"largest |height error| {he:.2e} m, largest |speed error| {ve:.2e} m/s, "
            f"median solve {st:.3f} s"
        )
    return "\n".join(lines)


def plot_bag(contents: BagContents | None, rows, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(8, 11.5), constrained_layout=True)
    if contents is not None and contents.odom:
        t, x, z = np.array(contents.odom).T
        axes[0].plot(x, z, lw=0.8)
    axes[0].set(xlabel="x [m]", ylabel="height above ground [m]", title="body path")
    steps = [r["step"] for r in rows]
    he = [abs(r["apex_height_error_m"]) for r in rows]
    ve = [abs(r["apex_speed_error_mps"]) for r in rows]
    axes[1].semilogy(steps, he, "o-", label="|apex height error| [m]")
    axes[1].semilogy(steps, ve, "s-", label="|apex speed error| [m/s]")
    for r in rows:
        if not r["success"]:
            axes[1].axvline(r["step"], color="r", label="fall")
    axes[1].axhline(1e-3, color="k", ls="--", lw=0.6)
    axes[1].set(xlabel="step", title="apex errors per step")
    axes[1].legend(fontsize=8)
    axes[2].bar(steps, [r["solve_time_s"] for r in rows], label="solve")
    axes[2].plot(steps, [r["latency_s"] for r in rows], "k.-", label="service latency")
    axes[2].set(xlabel="step", ylabel="[s]", title="planning time per step")
    axes[2].legend(fontsize=8)
    axes[3].plot(steps, [r["goal_speed_mps"] for r in rows], "k--", label="goal asked [m/s]")
    axes[3].plot(steps, [r["apex_speed_mps"] for r in rows], "o-", ms=3, label="apex speed [m/s]")
    axes[3].plot(steps, [r["ground_m"] for r in rows], "s-", ms=3, label="foothold height [m]")
    axes[3].set(xlabel="step", title="speed and ground per step")
    axes[3].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_bag_report(ns) -> int:
    from ..errors import CliError

    try:
        contents = read_bag(ns.bag)
    except BagError as exc:
        raise CliError(str(exc)) from None
    rows = step_rows(contents)
    print(f"bag {ns.bag}: " + ", ".join(f"{k} {v}" for k, v in sorted(contents.topics.items())))
    print(format_rows(rows))
    print(jump_line(contents))
    plot = ns.plot or str(Path(ns.bag).with_suffix(".png"))
    plot_bag(contents, rows, plot)
    print(f"plot -> {plot}")
    return 0
