"""What gait limits cost and buy: figures, solve time, and one gait drawn.

For each limit set (none, and the ones below) the same pairs of the wide
sample are planned cold, robust, from the leg state (0.8 l0, 0); a pair's time
is the median of --repeats whole plan_step calls, and the ratio against "none"
is taken pair by pair in the same run. Every solved plan is then simulated on
11 ground offsets in [-0.1, 0.1]; the table gives the worst simulated figures
(dense, between the collocation points too) and the largest apex error.

The figure (--plot) draws the steady gait (apex 1.1 l0, speed 1.0) without
limits and with the "crouch" set (shortest leg 0.65 l0, preferred apex leg
0.9 l0): body height and leg force of the nominal case, and the set point.

    python bench/gait_limits.py [--pairs 12] [--repeats 3] [--plot docs/results/gait_limits.png]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.gait import GaitLimits
from aslip_planner_ros.core.simulate import simulate_many
from aslip_planner_ros.core.solve.solver import PlanningError, plan_step
from aslip_planner_ros.world.samples import wide_pairs

LEG = (0.8, 0.0)
SETS = {
    "none": GaitLimits(),
    "leg >= 0.65": GaitLimits(min_leg_length=0.65),
    "crouch": GaitLimits(min_leg_length=0.65, apex_leg_length=0.9),
    "force <= 6.5": GaitLimits(max_leg_force=6.5),
}


def timed(cfg, start, goal, repeats):
    times, plan = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        try:
            plan = plan_step(cfg, start, goal, leg=LEG)
        except PlanningError:
            plan = None
        times.append(time.perf_counter() - t0)
    return plan, float(np.median(times))


def simulated_worst(plans):
    fig = {"force": 0.0, "leg": np.inf, "compression": 0.0, "error": 0.0, "fails": 0}
    for plan in plans:
        for r in simulate_many(plan):
            if not r.success:
                fig["fails"] += 1
                continue
            fig["force"] = max(fig["force"], r.peak_leg_force)
            fig["leg"] = min(fig["leg"], r.min_leg_length)
            fig["compression"] = max(fig["compression"], r.max_compression)
            err = max(abs(r.apex_height_error), abs(r.apex_speed_error))
            fig["error"] = max(fig["error"], err)
    return fig


def table(pairs, repeats):
    base = None
    print(f"{len(pairs)} wide pairs, robust cold from leg {LEG}, median of {repeats} calls")
    print(
        f"{'limits':<13} {'solved':>7} {'median s':>9} {'ratio':>6} {'force':>6} "
        f"{'leg':>6} {'compr':>6} {'apex err':>9} {'sim fails':>9}"
    )
    for name, limits in SETS.items():
        cfg = PlannerConfig(limits=limits)
        plan_step(cfg, (1.1, 1.0), (1.1, 1.0), leg=LEG)  # build the NLP first
        rows = [timed(cfg, s, g, repeats) for s, g in pairs]
        times = np.array([t for _, t in rows])
        solved = [p is not None for p, _ in rows]
        if base is None:
            base = times
        both = np.array(solved) & np.isfinite(base)
        ratio = np.median(times[both] / base[both]) if both.any() else float("nan")
        fig = simulated_worst([p for p, _ in rows if p is not None])
        print(
            f"{name:<13} {sum(solved):>3}/{len(pairs):<3} {np.median(times[solved]):9.3f} "
            f"{ratio:6.2f} {fig['force']:6.2f} {fig['leg']:6.3f} {fig['compression']:6.3f} "
            f"{fig['error']:9.2e} {fig['fails']:>9}",
            flush=True,
        )
    print("force [m g], leg = shortest leg [l0], compr = largest spring compression [l0]:")
    print("worst over the solved plans, each simulated on 11 ground offsets in [-0.1, 0.1]")


def plot(path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    for name in ("none", "crouch"):
        plan = plan_step(PlannerConfig(limits=SETS[name]), (1.1, 1.0), (1.1, 1.0), leg=LEG)
        nom = plan.nominal
        t = np.asarray(nom.time)
        w = plan.gait["worst"]
        label = (
            f"{name}: shortest leg {w['min_leg_length']:.2f} l0, "
            f"peak force {w['peak_leg_force']:.1f} m g (worst case)"
        )
        axes[0].plot(t, nom.y, label=label)
        axes[1].plot(t, nom.force, label=name)
        axes[2].plot(t, nom.r0, label=name)
    for ax, ylabel in zip(axes, ("body height [l0]", "leg force [m g]", "set point r0 [l0]")):
        ax.set_xlabel("time since apex [sqrt(l0/g)]")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6.5, loc="lower left")
    fig.suptitle("steady robust gait (apex 1.1 l0, 1.0 sqrt(g l0)), nominal case")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"figure {path}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=12)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--plot", default="")
    ns = ap.parse_args()
    table(wide_pairs(ns.pairs, seed=0), ns.repeats)
    if ns.plot:
        plot(ns.plot)


if __name__ == "__main__":
    main()
