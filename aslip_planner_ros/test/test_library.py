"""Gait library: build, reload, warm plans, resume, and the Dask path."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.simulate import simulate_many
from aslip_planner_ros.core.solve.library import GaitLibrary, LibraryError, check_path
from aslip_planner_ros.core.solve.solver import check_library, plan_step, plan_step_raw
from aslip_planner_ros.core.sweep import offset_sweep
from aslip_planner_ros.studies.library_build import build_library, grid_points, sweep_report

POINTS = grid_points([1.05, 1.15], [0.9, 1.1])  # 16 start/goal pairs
OFF_GRID = [((1.08, 0.97), (1.12, 1.04)), ((1.13, 1.06), (1.07, 0.93))]


def _arrays(path):
    with np.load(path) as f:
        return {k: f[k] for k in f.files}


def assert_same_library(path_a, path_b):
    """Same solutions and multipliers; same plans up to their solve timings."""
    a, b = _arrays(path_a), _arrays(path_b)
    assert a.keys() == b.keys()
    for k in a:
        if "_plan_" not in k:
            nan_ok = a[k].dtype.kind == "f"
            assert np.array_equal(a[k], b[k], equal_nan=nan_ok), k
    la, lb = GaitLibrary.load(path_a), GaitLibrary.load(path_b)
    for i in range(len(la)):
        pa, pb = la.plan("robust", i), lb.plan("robust", i)
        assert pa.setpoint.accel_coeffs == pb.setpoint.accel_coeffs
        assert pa.touchdown.angles == pb.touchdown.angles


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    out = tmp_path_factory.mktemp("lib") / "lib.npz"
    build_library(out, POINTS, PlannerConfig(), workers=2, sweep_points=21)
    return out


def test_the_build_reports_every_robust_entry_between_its_cases(library):
    parts = library.with_name(library.name + ".parts")
    lines = sweep_report(parts, len(POINTS))
    assert len(lines) == 3 and lines[0].startswith("offset sweep, 16 robust entries x 21")
    # Each entry's errors are its plan's, simulated again here.
    lib = GaitLibrary.load(library)
    with np.load(parts / "000005.npz") as shard:
        kept = shard["robust_sweep_errors"]
        assert "min_effort_sweep_errors" not in shard.files
    assert np.allclose(kept, offset_sweep(lib.plan("robust", 5)).apex_errors, rtol=0, atol=1e-9)
    assert kept.max() < 1e-3


def test_library_reloads_with_every_point(library):
    lib = GaitLibrary.load(library)
    assert len(lib) == 16 and lib.serves(PlannerConfig())
    assert lib.serves(PlannerConfig(max_wall_time=10.0, method="min_effort"))
    assert not lib.serves(PlannerConfig(nodes=(10, 20, 10)))
    assert not lib.serves(PlannerConfig(disturbances=(0.1, -0.1)))
    data = _arrays(library)
    assert data["robust_ok"].all() and data["min_effort_ok"].all()
    assert lib.plan("robust", 3).start == tuple(lib.keys[3][:2])


@pytest.mark.parametrize(
    "newton, quasi_newton, hessian", [(8, 10, "none"), (0, 10, "lbfgs"), (0, 0, "exact")]
)
@pytest.mark.parametrize("start, goal", OFF_GRID)
def test_warm_plans_pass_the_same_checks_as_cold_plans(
    library, start, goal, newton, quasi_newton, hessian
):
    lib = GaitLibrary.load(library)
    cfg = PlannerConfig(newton_warm_steps=newton, quasi_newton_warm_iter=quasi_newton)
    warm = plan_step(cfg, start, goal, library=lib)
    # The cold reference uses the same kind of Hessian as the warm solve.
    cold = plan_step(
        cfg.with_(cold_hessian="exact" if hessian == "exact" else "lbfgs"), start, goal
    )
    assert warm.solver.warm_start and not cold.solver.warm_start
    # The first attempt converged: the Newton corrector, else the quick L-BFGS one.
    assert warm.solver.hessian == hessian
    if hessian != "exact":
        # Near a library entry the quick attempt needs a few iterations. (An
        # exact-Hessian cold solve from the nominal seed can take fewer than
        # the exact warm start: 11 against 21 on the first pair.)
        assert warm.solver.iterations < cold.solver.iterations
    assert warm.solver.constraint_violation < cfg.tol
    for plan in (warm, cold):
        results = simulate_many(plan)
        assert all(r.success for r in results)
        assert max(abs(r.apex_height_error) for r in results) < 1e-3
        assert max(abs(r.apex_speed_error) for r in results) < 1e-3


def test_min_effort_warm_start(library):
    lib = GaitLibrary.load(library)
    plan = plan_step(PlannerConfig(method="min_effort"), *OFF_GRID[0], library=lib)
    assert plan.solver.warm_start
    assert abs(simulate_many(plan, [0.0])[0].apex_height_error) < 1e-3


def test_interrupted_build_resumes_to_the_same_library(library, tmp_path):
    parts = library.with_name(library.name + ".parts")
    copy = tmp_path / "lib.npz"
    shutil.copytree(parts, tmp_path / "lib.npz.parts")
    for i in (0, 5, 9, 15):  # as if the build had stopped before these
        (tmp_path / "lib.npz.parts" / f"{i:06d}.npz").unlink()
    kept = tmp_path / "lib.npz.parts" / "000001.npz"
    mtime = kept.stat().st_mtime_ns
    build_library(copy, POINTS, PlannerConfig(), workers=2)
    assert kept.stat().st_mtime_ns == mtime  # not redone
    assert_same_library(library, copy)


@pytest.mark.study
def test_dask_cluster_builds_the_same_library(library, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        out = build_library(
            tmp_path / "dask.npz", POINTS, PlannerConfig(), scheduler=cluster.scheduler_address
        )
    assert_same_library(library, out)


def test_library_fallback_when_the_budget_runs_out(library):
    """A budget too short for any solve: TIMEOUT, with the nearest stored robust
    plan as a flagged fallback."""
    from aslip_planner_ros.core.solve.solver import PlanningError

    lib = GaitLibrary.load(library)
    start, goal = OFF_GRID[0]
    with pytest.raises(PlanningError) as err:
        plan_step(PlannerConfig(), start, goal, library=lib, budget_s=1e-4, fallback="library")
    assert err.value.code == "TIMEOUT"
    plan = err.value.fallback
    assert plan.fallback == "library" and plan.method == "robust"
    nearest = lib.nearest("robust", start, goal, k=1)[0]
    assert plan.start == tuple(nearest.key[:2]) and plan.goal == tuple(nearest.key[2:])


def test_libraries_of_another_formulation_are_not_served(library):
    lib = GaitLibrary.load(library)
    lib.config = lib.config.with_(formulation=1)
    assert not lib.serves(PlannerConfig())


# -- a library file as untrusted input -------------------------------------------------
def _damaged(library, tmp_path, name, change):
    data = _arrays(library)
    change(data)
    path = tmp_path / name
    np.savez(path, **data)
    return path


def test_a_damaged_library_is_refused_with_the_reason(library, tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(np.random.default_rng(0).bytes(4096))
    with pytest.raises(LibraryError, match="cannot read"):
        GaitLibrary.load(junk)

    def version_2(d):
        d["format_version"] = np.int64(2)

    def nan_entry(d):
        d["robust_x"][0, :] = np.nan  # marked solved, but no solution

    def short_rows(d):
        d["robust_ok"] = d["robust_ok"][:-1]

    for change, why in (
        (version_2, "format version 2"),
        (nan_entry, "non-finite"),
        (short_rows, "robust_ok"),
    ):
        with pytest.raises(LibraryError, match=why):
            GaitLibrary.load(_damaged(library, tmp_path, f"{change.__name__}.npz", change))

    def narrow(d):  # entries of another NLP width, with the configured config
        for f in ("x", "lam_x"):
            d[f"robust_{f}"] = d[f"robust_{f}"][:, :-3]

    lib = GaitLibrary.load(_damaged(library, tmp_path, "narrow.npz", narrow))
    assert lib.serves(PlannerConfig())
    with pytest.raises(LibraryError, match="variables"):
        check_library(PlannerConfig(), lib)
    check_library(PlannerConfig(), GaitLibrary.load(library))  # the intact one passes


def test_a_library_without_a_method_or_with_an_unknown_one_is_read(library, tmp_path):
    """A file without minimum-effort entries (written before that method
    existed, say, so with no method list) serves its robust entries and
    takes minimum-effort ones; a method this planner does not know is kept
    row for row and never served."""

    def robust_and_unknown(d):
        for k in [k for k in d if k.startswith("min_effort_")]:
            d["future" + k[len("min_effort") :]] = d.pop(k)
        d.pop("methods", None)

    lib = GaitLibrary.load(_damaged(library, tmp_path, "old.npz", robust_and_unknown))
    assert lib.methods == ("robust", "min_effort", "future")
    assert lib.solved("robust") == 16 and lib.solved("min_effort") == 0
    assert lib.nearest("min_effort", *OFF_GRID[0]) == []
    start, goal = OFF_GRID[0]
    assert len(lib.nearest("robust", start, goal, k=2)) == 2 and lib.serves(PlannerConfig())
    plan, raw = plan_step_raw(PlannerConfig(method="min_effort"), start, goal)
    lib.add("min_effort", (*start, *goal), raw, plan)
    again = GaitLibrary.load(lib.save(tmp_path / "old.npz"))
    assert len(again) == 17 and again.solved("min_effort") == 1 and again.solved("robust") == 16
    data = _arrays(tmp_path / "old.npz")
    assert list(data["methods"]) == ["robust", "min_effort", "future"]
    assert data["future_ok"].shape == (17,) and data["future_ok"].sum() == 16
    entry = again.nearest("min_effort", start, goal, k=1)[0]
    assert entry.key == (*start, *goal) and np.array_equal(entry.x, raw.x)

    def listed_but_absent(d):
        d["methods"] = np.array(["robust", "min_effort", "other"])

    with pytest.raises(LibraryError, match="lists the method other"):
        GaitLibrary.load(_damaged(library, tmp_path, "absent.npz", listed_but_absent))


def test_library_paths_the_node_may_use(tmp_path):
    (tmp_path / "lib.npz").write_bytes(b"")
    check_path(str(tmp_path / "lib.npz"), learn=False)
    check_path(str(tmp_path / "new.npz"), learn=True)  # a new file to learn into
    refused = [
        (tmp_path / "new.npz", False),  # nothing to read
        (tmp_path / "missing" / "new.npz", True),  # no such directory
        (tmp_path, True),  # a directory
        (tmp_path / "lib.npz" / "x.npz", True),  # under a file
    ]
    texts = set()
    for path, learn in refused:
        with pytest.raises(LibraryError) as err:
            check_path(str(path), learn)
        texts.add(str(err.value).replace(repr(str(path)), "PATH"))
    assert len(texts) == 1  # the refusal says nothing of what lies at the path


def test_a_save_follows_no_planted_link_and_overwrites_no_other_file(library, tmp_path):
    import os

    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    path = tmp_path / "lib.npz"
    shutil.copy(library, path)
    lib = GaitLibrary.load(path)
    # Links at the temporary names a save used to take (its pid was public).
    for pid in range(os.getpid() - 5, os.getpid() + 5):
        (tmp_path / f".lib.npz.{pid}.tmp.npz").symlink_to(victim)
    lib.save(path)
    assert victim.read_text() == "keep me"
    assert len(GaitLibrary.load(path)) == len(lib)
    # Another file put in its place since it was read is not overwritten.
    other = tmp_path / "other.npz"
    other.write_bytes(b"someone else's")
    os.replace(other, path)
    with pytest.raises(LibraryError, match="changed since it was read"):
        lib.save(path)
    assert path.read_bytes() == b"someone else's"
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp.npz") and not p.is_symlink()]


def test_warm_attempts_try_the_quick_one_from_every_entry_before_an_exact_one():
    """An exact-Hessian warm start that fails can take seconds (59 iterations,
    4.3 s on one wide request): every entry's L-BFGS attempt runs first. Where
    cases share a touchdown (a slack cost) there is no L-BFGS attempt."""
    from aslip_planner_ros.core.nlp.ipopt import WARM, WARM_LBFGS
    from aslip_planner_ros.core.solve.solver import _warm_attempts

    entries = ["nearest", "next"]
    order = _warm_attempts(PlannerConfig(), entries)
    order = [a for a in order if a[0] in (WARM, WARM_LBFGS)]  # IPOPT's (Newton's first)
    assert order == [
        (WARM_LBFGS, "nearest"),
        (WARM_LBFGS, "next"),
        (WARM, "nearest"),
        (WARM, "next"),
    ]
    from aslip_planner_ros.core.cases import case_set
    from aslip_planner_ros.core.model import ModelParams

    shared = PlannerConfig(disturbances=case_set("height+impedance", ModelParams()))
    assert not shared.quick_warm_used
    assert _warm_attempts(shared, entries) == [(WARM, "nearest"), (WARM, "next")]
