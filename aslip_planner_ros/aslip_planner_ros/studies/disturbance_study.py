"""The study beyond ground height: minimum-effort, height-robust (the paper's),
combined robust plans (core.cases case sets) and policy plans (the combined
case set planned with a stance feedback: method robust_feedback), each
simulated over ground height x ground stiffness (x start-speed error)
disturbances.

`aslip experiment --disturbances height+impedance|all` writes its records
(methods "combined" and "policy" beside "min_effort" and "robust"; `--methods`
picks some); `aslip report` adds the table and the failure/error maps, a
column per method the records hold. Leg units throughout.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..core.cases import CaseSpec
from ..core.model import ModelParams

# The plans the study compares (the combined one is robust with a whole case
# set; the policy one plans the same cases with a stance feedback).
COMPARED = ("min_effort", "robust", "combined", "policy")
LABELS = {
    "min_effort": "min-effort",
    "robust": "height-robust",
    "combined": "combined robust",
    "policy": "policy (robust_feedback)",
}
# Simulated grid: offsets include the optimised ones (0, +-0.05, +-0.1) and
# the ones between; stiffness includes the optimised 40 and 200 (2x and 10x
# the leg's) and values between and beyond; inf = rigid.
SIM_OFFSETS = (-0.1, -0.075, -0.05, 0.0, 0.025, 0.05, 0.1)
SIM_STIFFNESS = (math.inf, 1000.0, 200.0, 100.0, 40.0)
SIM_SPEED_ERRORS = (-0.02, 0.0, 0.01, 0.02)
GROUND_DAMPING_RATIO = 1.0


def config_for(method: str, case_set_name: str):
    from ..core.cases import case_set
    from ..core.config import PlannerConfig

    if method == "min_effort":
        return PlannerConfig(method="min_effort")
    if method == "robust":
        return PlannerConfig()
    if method == "policy":  # the method's own plans: no open-loop stand-in
        cfg = PlannerConfig(method="robust_feedback").with_(open_loop_stand_in=False)
    else:
        cfg = PlannerConfig()
    return cfg.with_(disturbances=case_set(case_set_name, cfg.model))


def sim_grid(case_set_name: str, damping: float = ModelParams.damping) -> list:
    """The simulated disturbances (cases.CaseSpec): ground offset x ground
    stiffness (x start-speed error for the set "all"); the ground's damping
    GROUND_DAMPING_RATIO times the leg's (damping)."""
    speeds = SIM_SPEED_ERRORS if case_set_name == "all" else (0.0,)
    b = GROUND_DAMPING_RATIO * damping
    return [
        CaseSpec(d, k, 0.0 if math.isinf(k) else b, speed_error=v)
        for d in SIM_OFFSETS
        for k in SIM_STIFFNESS
        for v in speeds
    ]


def simulate_grid(plan, case_set_name: str) -> list:
    """The records (SimResult.record) of the plan over sim_grid."""
    from ..core.simulate import simulate_case

    damping = plan.config.get("model", {}).get("damping", ModelParams.damping)
    out = []
    for spec in sim_grid(case_set_name, damping):
        rec = simulate_case(plan, spec).record()
        rec["ground_stiffness"] = None if spec.ground.rigid else spec.ground_stiffness
        out.append(rec)
    return out


def plan_figures(plan) -> dict:
    """Price of a plan: effort (integral of r0''^2 over the nominal step) and
    the nominal case's peak leg force [m g]."""
    t = np.linspace(0.0, plan.nominal.duration, 2001)
    _, _, acc = plan.setpoint.evaluate(t)
    return {
        "effort": float(np.trapezoid(acc**2, t)),
        "peak_leg_force": float(max(plan.nominal.force)),
    }


def optimised(sim: dict, cases) -> bool:
    """Whether a simulated disturbance is one of these cases (CaseSpecs: the
    combined plan's config.cases); ground damping is the study's throughout."""
    if sim.get("case") is not None:  # simulate_case records the case it ran
        got = CaseSpec.from_dict(sim["case"])
        return any(got.close_to(c) for c in cases)
    # Records written before they carried their case: the fields the study varied.
    k = sim.get("ground_stiffness")
    got = (sim["offset"], math.inf if k is None else k, sim.get("start_speed_error", 0.0))
    return any(
        np.allclose(got, (c.offset, c.ground_stiffness, c.speed_error), rtol=0, atol=1e-9)
        for c in cases
    )


def _err(s: dict) -> float:
    return max(abs(s["apex_height_error"]), abs(s["apex_speed_error"]))


def method_stats(records, method: str, case_set_name: str) -> dict:
    recs = [r for r in records if r["method"] == method]
    solved = [r for r in recs if r["solved"]]
    sims = [s for r in solved for s in r["sims"]]
    ok = [s for s in sims if s["success"]]
    cases = config_for("combined", case_set_name).cases
    at = [_err(s) for s in ok if optimised(s, cases)]
    between = [_err(s) for s in ok if not optimised(s, cases)]
    rigid = [_err(s) for s in ok if s.get("ground_stiffness") is None]
    soft = [_err(s) for s in ok if s.get("ground_stiffness") is not None]

    def q(v, p):
        return float(np.percentile(v, p)) if v else math.nan

    return {
        "plans": len(recs),
        "solved": len(solved),
        # The whole plan_step call: a staged solve (solver.staged_seed) is two NLPs.
        "solve_median": q([r["total_time"] for r in solved], 50),
        "simulations": len(sims),
        "sim_fail": (len(sims) - len(ok)) / len(sims) if sims else math.nan,
        "err_median": q([_err(s) for s in ok], 50),
        "err_p95": q([_err(s) for s in ok], 95),
        "err_max_rigid": max(rigid, default=math.nan),
        "err_median_soft": q(soft, 50),
        "err_max_optimised": max(at, default=math.nan),
        "err_max_between": max(between, default=math.nan),
        "effort_median": q([r["effort"] for r in solved if "effort" in r], 50),
        "force_median": q([r["peak_leg_force"] for r in solved if "peak_leg_force" in r], 50),
    }


def solve_time_ratio(records, method: str = "combined") -> float:
    """Median over pairs of method / height-robust plan_step call time."""
    t = {}
    for r in records:
        if r["solved"] and r["method"] in ("robust", method):
            t.setdefault(r["pair"], {})[r["method"]] = r["total_time"]
    ratios = [v[method] / v["robust"] for v in t.values() if len(v) == 2]
    return float(np.median(ratios)) if ratios else math.nan


def is_study(records) -> bool:
    """Whether records are this study's (not the paper's, on rigid ground)."""
    own = COMPARED[2:]  # the methods the paper's study does not run
    return any(r.get("case_set", "height") != "height" or r["method"] in own for r in records)


def methods_in(records) -> tuple:
    """The compared methods the records hold, in COMPARED's order."""
    held = {r["method"] for r in records}
    return tuple(m for m in COMPARED if m in held)


def markdown(records) -> str:
    # Records written before they named their case set were height+impedance's.
    name = next((r["case_set"] for r in records if r.get("case_set")), "height+impedance")
    columns = methods_in(records)
    stats = {m: method_stats(records, m, name) for m in columns}
    rows = [
        ("plans solved", lambda s: f"{s['solved']}/{s['plans']}"),
        ("plan call time median [s]", lambda s: f"{s['solve_median']:.3f}"),
        ("simulated disturbances that failed", lambda s: f"{100 * s['sim_fail']:.1f} %"),
        ("apex error median", lambda s: f"{s['err_median']:.1e}"),
        ("apex error 95th pct", lambda s: f"{s['err_p95']:.1e}"),
        ("largest apex error, rigid ground", lambda s: f"{s['err_max_rigid']:.1e}"),
        ("apex error median, soft ground", lambda s: f"{s['err_median_soft']:.1e}"),
        ("largest apex error at the combined cases", lambda s: f"{s['err_max_optimised']:.1e}"),
        ("largest apex error between them", lambda s: f"{s['err_max_between']:.1e}"),
        ("effort median (integral of r0''^2)", lambda s: f"{s['effort_median']:.2f}"),
        ("nominal peak leg force median [m g]", lambda s: f"{s['force_median']:.2f}"),
    ]
    head = " | ".join(LABELS[m] for m in columns)
    lines = [
        f"Disturbance study, case set {name!r}: simulated over offsets {list(SIM_OFFSETS)} "
        f"x ground stiffness {['rigid' if math.isinf(k) else k for k in SIM_STIFFNESS]}"
        + (f" x start-speed errors {list(SIM_SPEED_ERRORS)}" if name == "all" else "")
        + f" (ground damping {GROUND_DAMPING_RATIO}x the leg's); apex error = the larger of "
        "height and speed error [leg units].",
        "",
        f"| | {head} |",
        "|---" * (len(columns) + 1) + "|",
        *(f"| {label} | {' | '.join(f(stats[m]) for m in columns)} |" for label, f in rows),
        "",
        *(
            f"Plan call time, {m} over height-robust (median of per-pair ratios): "
            f"{solve_time_ratio(records, m):.2f}x."
            for m in ("combined", "policy")
            if m in columns
        ),
    ]
    return "\n".join(lines)


def write_maps(records, path) -> Path:
    """Per method: failure rate and median apex error over the pairs, on the
    ground offset x ground stiffness grid (start-speed error 0)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    ks = ["rigid" if math.isinf(k) else f"{k:g}" for k in SIM_STIFFNESS]
    columns = methods_in(records)
    fig, axes = plt.subplots(
        2, len(columns), figsize=(4.4 * len(columns), 7), constrained_layout=True, squeeze=False
    )
    for col, method in enumerate(columns):
        err = np.full((len(SIM_STIFFNESS), len(SIM_OFFSETS)), np.nan)
        fail = np.zeros_like(err)
        for i, k in enumerate(SIM_STIFFNESS):
            for j, d in enumerate(SIM_OFFSETS):
                cell = [
                    s
                    for r in records
                    if r["method"] == method and r["solved"]
                    for s in r["sims"]
                    if abs(s["offset"] - d) < 1e-9
                    and abs(s.get("start_speed_error", 0.0)) < 1e-12
                    and (s.get("ground_stiffness") or math.inf) == k
                ]
                ok = [_err(s) for s in cell if s["success"]]
                fail[i, j] = 1 - len(ok) / len(cell) if cell else np.nan
                err[i, j] = np.median(ok) if ok else np.nan
        for row, (data, title, kw) in enumerate(
            (
                (fail, "failure rate", {"vmin": 0, "vmax": 1, "cmap": "Reds"}),
                (np.maximum(err, 1e-8), "median apex error", {"norm": LogNorm(1e-6, 0.5)}),
            )
        ):
            ax = axes[row, col]
            im = ax.imshow(data, aspect="auto", origin="lower", **kw)
            ax.set_xticks(range(len(SIM_OFFSETS)), [f"{d:+.3f}" for d in SIM_OFFSETS], rotation=60)
            ax.set_yticks(range(len(ks)), ks)
            ax.set(title=f"{LABELS[method]}: {title}", xlabel="ground offset [l0]")
            if col == 0:
                ax.set_ylabel("ground stiffness [m g/l0]")
            fig.colorbar(im, ax=ax)
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
