"""Turn experiment records into the paper's numbers, side by side with its values,
and draw the figures."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.sweep import OffsetSweep, summary

# Published values (paper, Results): solve times in MATLAB on an i7-7700k.
PAPER = {
    "min_effort": {"solve_mean": 0.90, "solve_p95": 3.1, "time_per_iter": 0.01, "sim_fail": 0.14},
    "robust": {"solve_mean": 4.3, "solve_p95": 8.9, "time_per_iter": 0.2, "sim_fail": 0.0},
    "height_ratio": 43.0,
    "speed_ratio": 81.0,
}


def _sims_by_offset(rec):
    return {round(s["offset"], 9): s for s in rec.get("sims", [])}


def method_stats(records, method) -> dict:
    recs = [r for r in records if r["method"] == method]
    solved = [r for r in recs if r["solved"]]
    times = np.array([r["wall_time"] for r in solved])
    per_iter = np.array([r["wall_time"] / max(r["iterations"], 1) for r in solved])
    sims = [s for r in solved for s in r["sims"]]
    fails = [s for s in sims if not s["success"]]
    ok = [s for s in sims if s["success"]]
    return {
        "plans": len(recs),
        "solved": len(solved),
        "solve_rate": len(solved) / len(recs) if recs else float("nan"),
        "solve_mean": float(times.mean()) if len(times) else float("nan"),
        "solve_median": float(np.median(times)) if len(times) else float("nan"),
        "solve_p95": float(np.percentile(times, 95)) if len(times) else float("nan"),
        "iterations_median": float(np.median([r["iterations"] for r in solved])) if solved else 0,
        "time_per_iter": float(per_iter.mean()) if len(per_iter) else float("nan"),
        "simulations": len(sims),
        "sim_fail": len(fails) / len(sims) if sims else float("nan"),
        "fail_reasons": _count(s["reason"] for s in fails),
        "max_height_error": max((abs(s["apex_height_error"]) for s in ok), default=float("nan")),
        "max_speed_error": max((abs(s["apex_speed_error"]) for s in ok), default=float("nan")),
        # Between the cases (records written before 0.28 have no sweep).
        "sweep": summary([OffsetSweep.from_record(r["sweep"]) for r in solved if "sweep" in r]),
    }


def _count(items) -> dict:
    out: dict = {}
    for it in items:
        out[it] = out.get(it, 0) + 1
    return out


def error_ratios(records) -> dict:
    """Minimum-effort over robust apex errors, on runs where neither failed.

    Reported as the ratio of the mean absolute errors (the per-run ratio is
    unbounded near zero offset, where both errors are at solver precision),
    and as the median per-run ratio excluding zero offset.
    """
    by_pair = {}
    for r in records:
        if r["solved"]:
            by_pair.setdefault(r["pair"], {})[r["method"]] = _sims_by_offset(r)
    he_m, he_r, ve_m, ve_r = [], [], [], []
    per_run_h, per_run_v = [], []
    for methods in by_pair.values():
        if set(methods) != {"min_effort", "robust"}:
            continue
        for off, m in methods["min_effort"].items():
            rb = methods["robust"].get(off)
            if rb is None or not (m["success"] and rb["success"]):
                continue
            hm, hr = abs(m["apex_height_error"]), abs(rb["apex_height_error"])
            vm, vr = abs(m["apex_speed_error"]), abs(rb["apex_speed_error"])
            he_m.append(hm), he_r.append(hr), ve_m.append(vm), ve_r.append(vr)
            if abs(off) > 1e-9:
                per_run_h.append(hm / max(hr, 1e-12))
                per_run_v.append(vm / max(vr, 1e-12))
    if not he_m:
        return {"runs": 0}
    return {
        "runs": len(he_m),
        "height_ratio": float(np.mean(he_m) / np.mean(he_r)),
        "speed_ratio": float(np.mean(ve_m) / np.mean(ve_r)),
        "height_ratio_median_per_run": float(np.median(per_run_h)) if per_run_h else None,
        "speed_ratio_median_per_run": float(np.median(per_run_v)) if per_run_v else None,
    }


@dataclass
class Report:
    data: dict

    def markdown(self) -> str:
        d = self.data
        me, rb = d["min_effort"], d["robust"]
        pm = {k: f"{v:.2f}" for k, v in PAPER["min_effort"].items()}
        pr = {k: f"{v:.2f}" for k, v in PAPER["robust"].items()}
        rows = [
            (
                "plans solved",
                f"{me['solved']}/{me['plans']}",
                "-",
                f"{rb['solved']}/{rb['plans']}",
                "-",
            ),
            (
                "solve time mean [s]",
                f"{me['solve_mean']:.3f}",
                pm["solve_mean"],
                f"{rb['solve_mean']:.3f}",
                pr["solve_mean"],
            ),
            (
                "solve time median [s]",
                f"{me['solve_median']:.3f}",
                "-",
                f"{rb['solve_median']:.3f}",
                "-",
            ),
            (
                "solve time 95th pct [s]",
                f"{me['solve_p95']:.3f}",
                pm["solve_p95"],
                f"{rb['solve_p95']:.3f}",
                pr["solve_p95"],
            ),
            (
                "time per iteration [s]",
                f"{me['time_per_iter']:.4f}",
                pm["time_per_iter"],
                f"{rb['time_per_iter']:.4f}",
                pr["time_per_iter"],
            ),
            (
                "median iterations",
                f"{me['iterations_median']:.0f}",
                "-",
                f"{rb['iterations_median']:.0f}",
                "-",
            ),
            (
                "disturbances that failed",
                f"{100 * me['sim_fail']:.1f} %",
                "14 %",
                f"{100 * rb['sim_fail']:.1f} %",
                "0 %",
            ),
            (
                "largest apex height error",
                f"{me['max_height_error']:.2e}",
                "-",
                f"{rb['max_height_error']:.2e}",
                "< 1e-3 (example)",
            ),
            (
                "largest apex speed error",
                f"{me['max_speed_error']:.2e}",
                "-",
                f"{rb['max_speed_error']:.2e}",
                "< 1e-3 (example)",
            ),
        ]
        lines = [
            "| | min-effort | paper | robust | paper |",
            "|---|---|---|---|---|",
            *(f"| {' | '.join(str(c) for c in row)} |" for row in rows),
        ]
        er = d["error_ratios"]
        if er.get("runs"):
            lines += [
                "",
                f"Apex error ratio, min-effort over robust, on {er['runs']} runs where neither "
                f"failed (ratio of mean errors): height {er['height_ratio']:.0f}x "
                f"(paper {PAPER['height_ratio']:.0f}x), speed {er['speed_ratio']:.0f}x "
                f"(paper {PAPER['speed_ratio']:.0f}x); median per-run ratio (offset != 0): "
                f"height {er['height_ratio_median_per_run']:.0f}x, "
                f"speed {er['speed_ratio_median_per_run']:.0f}x.",
            ]
        sw = rb.get("sweep", {})
        if sw.get("plans"):
            offs = sw["offsets"]
            lines += [
                "",
                f"Robust plans between the cases ({sw['plans']} plans, {len(offs)} ground offsets "
                f"in +-{max(offs):g}): largest apex error {sw['largest']:.2e} at offset "
                f"{sw['worst_offset']:+g}; {sw['plans_over_aim']} plans over {sw['aim']:g}; "
                f"{sw['falls']} falls.",
                "",
                "| offset | " + " | ".join(f"{o:+.2f}" for o in offs) + " |",
                "|---|" + "---|" * len(offs),
                "| largest apex error | "
                + " | ".join(f"{e:.0e}" for e in sw["largest_per_offset"])
                + " |",
            ]
        for name in ("min_effort", "robust"):
            if d[name]["fail_reasons"]:
                lines.append(f"\n{name} simulation failures by reason: {d[name]['fail_reasons']}")
        return "\n".join(lines)


def build_report(records) -> Report:
    data = {m: method_stats(records, m) for m in ("min_effort", "robust")}
    data["error_ratios"] = error_ratios(records)
    data["paper"] = PAPER
    return Report(data)


def write_figures(records, folder, example=((1.1, 1.0), (1.1, 1.0))) -> list:
    """Solve-time histogram from the records, and the paper's plan and
    simulation figures for an example steady gait."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..core.config import PlannerConfig
    from ..core.plotting import plot_plan, plot_simulation
    from ..core.simulate import simulate_many
    from ..core.solve.solver import plan_step

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for method, color in (("min_effort", "tab:blue"), ("robust", "tab:orange")):
        t = [r["wall_time"] for r in records if r["method"] == method and r["solved"]]
        if t:
            ax.hist(
                t,
                bins=np.geomspace(max(min(t), 1e-3), max(t) * 1.01, 30),
                alpha=0.6,
                color=color,
                label=f"{method} (median {np.median(t):.3f} s)",
            )
    ax.set_xscale("log")
    ax.set(xlabel="solve time [s]", ylabel="plans", title="solve times")
    ax.legend()
    paths.append(folder / "solve_times.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    start, goal = example
    runs = {}
    for method in ("robust", "min_effort"):
        plan = plan_step(PlannerConfig(method=method), start, goal)
        name = "fig4_robust_plan.png" if method == "robust" else "fig3_min_effort_plan.png"
        paths.append(folder / name)
        plot_plan(plan, paths[-1])
        runs[method] = (plan, simulate_many(plan))
    paths.append(folder / "fig5_simulation.png")
    plot_simulation(runs, paths[-1], title=f"simulation {start} -> {goal}")
    return paths
