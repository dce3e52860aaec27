"""Figures like the paper's: plans (body path, set point, leg force) and
simulation comparisons over ground disturbances."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .plan import Plan  # noqa: E402

PHASE_STYLE = {0: ":", 1: "-", 2: "--"}


def _case_colors(n):
    return plt.cm.viridis(np.linspace(0.0, 0.9, max(n, 1)))


def plot_plan(plan: Plan, path) -> None:
    """Body path, set point and leg force of every optimised case."""
    fig, axes = plt.subplots(3, 1, figsize=(7, 9), constrained_layout=True)
    colors = _case_colors(len(plan.cases))
    for case, color in zip(plan.cases, colors):
        label = f"ground {case.offset:+.2f}" if plan.robust else "nominal"
        axes[0].plot(case.x, case.y, color=color, label=label)
        axes[2].plot(case.time, case.force, color=color)
        axes[1].axvline(case.t_touchdown, color=color, lw=0.6, ls=":")
        axes[1].axvline(case.t_liftoff, color=color, lw=0.6, ls="--")
    t_end = max(c.duration for c in plan.cases)
    t = np.linspace(0.0, t_end, 400)
    r0, _, acc = plan.setpoint.evaluate(t)
    axes[1].plot(t, r0, "k", label="set point r0")
    ax2 = axes[1].twinx()
    ax2.plot(t, acc, color="tab:red", lw=0.8)
    ax2.set_ylabel("r0'' [g]", color="tab:red")
    axes[0].set(
        xlabel="x [l0]",
        ylabel="height above ground [l0]",
        title=f"{plan.method} plan {plan.start} -> {plan.goal}",
    )
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[0].legend(fontsize=7)
    axes[1].set(
        xlabel="time since apex [sqrt(l0/g)]",
        ylabel="r0 [l0]",
        title="set point (dotted: touchdown, dashed: lift-off)",
    )
    axes[2].set(xlabel="time since apex [sqrt(l0/g)]", ylabel="leg force [m g]")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_simulation(runs: dict, path, title="") -> None:
    """runs: {label: (plan, [SimResult])}. Paths over the disturbances and
    apex errors per disturbance, one colour per method."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 8), constrained_layout=True)
    palette = ["tab:blue", "tab:orange", "tab:green", "tab:red"]
    width = 0.8 / max(len(runs), 1)
    for k, (label, (_plan, results)) in enumerate(runs.items()):
        color = palette[k % len(palette)]
        for i, res in enumerate(results):
            tr = res.trace
            if len(tr.get("t", [])):
                axes[0].plot(
                    tr["x"],
                    tr["y"],
                    color=color,
                    lw=0.8,
                    ls="-" if res.success else ":",
                    label=label if i == 0 else None,
                )
            if not res.success:
                axes[0].plot(tr["x"][-1:], tr["y"][-1:], "x", color=color)
        offsets = np.array([r.offset for r in results])
        err = np.array([abs(r.apex_height_error) if r.success else np.nan for r in results])
        x = np.arange(len(offsets)) + (k - (len(runs) - 1) / 2) * width
        axes[1].bar(x, np.nan_to_num(err, nan=0.0) + 1e-12, width, color=color, label=label)
        for xi, e in zip(x, err):
            if np.isnan(e):
                axes[1].text(xi, 1e-6, "fail", rotation=90, ha="center", fontsize=7)
        axes[1].set_xticks(np.arange(len(offsets)), [f"{d:+.2f}" for d in offsets], fontsize=7)
    axes[0].set(xlabel="x [l0]", ylabel="height above ground [l0]", title=title or "simulation")
    axes[0].legend(fontsize=8)
    axes[1].set_yscale("log")
    axes[1].axhline(1e-3, color="k", lw=0.6, ls="--")
    axes[1].set(xlabel="ground offset [l0]", ylabel="|apex height error| [l0]")
    axes[1].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
