"""Gait library: stored solutions over a grid of start/goal apexes, for warm starts.

File format (one NumPy .npz, loaded with np.load; no pickle):

    format_version   int, 1
    config_json      JSON of the PlannerConfig the entries were solved with
    keys             (N, 4) float: start height, start speed, goal height, goal speed
    methods          (M,) str: the plan methods the file holds (files written
                     before 0.20 have no list: the methods with an <m>_ok array)
    <m>_ok           (N,) bool, for each method m the file holds: solved
    <m>_x            (N, nx_m) decision vectors (NaN rows where not solved)
    <m>_lam_x        (N, nx_m) bound multipliers
    <m>_lam_g        (N, ng_m) constraint multipliers
    <m>_span         (N,) control-point span of the solution (robust; 1.0 otherwise)
    <m>_plan_blob    (B,) uint8: the zlib-compressed plan JSONs, one after another
    <m>_plan_offsets (N+1,) int: entry i is blob[offsets[i]:offsets[i+1]] (empty if unsolved)

A method the file does not hold (it was written before the method existed,
or by a build of one method) is read as one with no solved entry, and
entries added for it are saved; a method this planner does not know is kept
as it is, row for row, and never served.

Lookups normalise each coordinate by the grid's range and search a k-d tree.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
import tempfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ..config import PlannerConfig
from ..methods import stored_method_names
from ..plan import Plan

FORMAT_VERSION = 1
# The methods a library stores: the warm starts of the planner node, which
# serves no method whose plans carry a stance feedback policy.
METHODS = stored_method_names()


class LibraryError(ValueError):
    pass


def check_path(path, learn: bool) -> None:
    """A library path the node may use: an existing regular file, or (to be
    created by learning) a new name in an existing directory. One message for
    every refusal, so that it tells nothing of what lies at the path."""
    if not path:
        return
    p = Path(path)
    try:
        st = os.stat(p)
        usable = stat.S_ISREG(st.st_mode)
    except FileNotFoundError:
        usable = learn and p.parent.is_dir() and not os.path.lexists(p)
    except OSError:
        usable = False
    if not usable:
        raise LibraryError(
            f"gait library {str(path)!r} is not usable: it must be a readable regular file, "
            "or with library_learn a new file in an existing directory"
        )


def _identity(path) -> tuple | None:
    """What says a file is still the one read or written: device, inode, size, mtime."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, stat.S_IFMT(st.st_mode))


def _append_row(rows: np.ndarray, row) -> np.ndarray:
    """rows with one more row: row, or NaN (an unsolved method) of the same width."""
    width = len(row) if row is not None else rows.shape[1]
    if rows.shape[1] != width:  # the first solution of this method: widen the NaN rows
        rows = np.full((rows.shape[0], width), np.nan)
    new = np.full(width, np.nan) if row is None else np.asarray(row, float)
    return np.vstack([rows, new[None, :]])


@dataclass
class LibraryEntry:
    key: tuple
    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    span: float
    index: int = -1  # row in the library


def methods_held(data: dict) -> tuple:
    """The methods a library file holds: its list, or (a file written before
    the list) those with an <m>_ok array."""
    if "methods" in data:
        return tuple(str(m) for m in np.atleast_1d(data["methods"]))
    return tuple(k[: -len("_ok")] for k in data if k.endswith("_ok"))


def _no_entries(n: int) -> dict:
    """The arrays of a method with none of n entries solved (before its first
    solution, the decision vectors' width is 0)."""
    empty = np.full((n, 0), np.nan)
    arrays = {"ok": np.zeros(n, bool), "x": empty, "lam_x": empty, "lam_g": empty}
    arrays["span"] = np.full(n, np.nan)
    arrays["plan_blob"] = np.zeros(0, np.uint8)
    arrays["plan_offsets"] = np.zeros(n + 1, np.int64)
    return arrays


def _check_arrays(data: dict, methods: tuple) -> None:
    """ValueError unless the arrays have the layout of the module docstring,
    for each of methods, with finite values wherever an entry is marked solved."""
    keys = np.asarray(data["keys"])
    if keys.ndim != 2 or keys.shape[1] != 4 or not np.isfinite(keys).all():
        raise ValueError(f"keys must be finite, (N, 4); got shape {keys.shape}")
    n = len(keys)
    for m in methods:
        if f"{m}_ok" not in data:
            raise ValueError(f"the file lists the method {m} but holds no {m}_ok")
        ok = np.asarray(data[f"{m}_ok"])
        if ok.dtype != bool or ok.shape != (n,):
            raise ValueError(f"{m}_ok must be ({n},) bool; got {ok.dtype} {ok.shape}")
        for f in ("x", "lam_x", "lam_g"):
            a = np.asarray(data[f"{m}_{f}"])
            if a.ndim != 2 or (ok.any() and a.shape[0] != n):
                raise ValueError(f"{m}_{f} must have {n} rows; got shape {a.shape}")
            if ok.any() and not np.isfinite(a[ok]).all():
                raise ValueError(f"{m}_{f} has non-finite values in solved entries")
        span = np.asarray(data[f"{m}_span"])
        if span.shape != (n,) or not np.isfinite(span[ok]).all():
            raise ValueError(f"{m}_span must be ({n},), finite where solved")
        off = np.asarray(data[f"{m}_plan_offsets"])
        blob = np.asarray(data[f"{m}_plan_blob"])
        if (
            off.shape != (n + 1,)
            or off[0] != 0
            or np.any(np.diff(off) < 0)
            or off[-1] != blob.size
            or blob.dtype != np.uint8
        ):
            raise ValueError(f"{m}_plan_offsets do not index {m}_plan_blob")


def solve_grid_point(config_dict: dict, index: int, key, sweep_points: int = 0) -> dict:
    """Solve one grid point both ways (a picklable task for any executor);
    with sweep_points, each plan of a method that plans disturbances is
    simulated at that many ground offsets over its range (core.sweep) and
    its apex errors kept beside it."""
    from ..sweep import offset_sweep
    from .solver import PlanningError, plan_step_raw

    base = PlannerConfig.from_dict(config_dict)
    start, goal = (key[0], key[1]), (key[2], key[3])
    out = {"index": index, "key": list(key)}
    for method in METHODS:
        cfg = base.with_(method=method)
        try:
            plan, raw = plan_step_raw(cfg, start, goal)
        except PlanningError as exc:
            out[method] = {"ok": False, "error": f"{exc.code}: {exc}"}
            continue
        out[method] = {
            "ok": True,
            "x": raw.x,
            "lam_x": raw.lam_x,
            "lam_g": raw.lam_g,
            "span": raw.problem.param(raw.params, "span"),
            "plan": zlib.compress(json.dumps(plan.to_dict()).encode()),
            "wall_time": plan.solver.wall_time,
        }
        if sweep_points and cfg.plan_method.plans_disturbances:
            out[method]["sweep"] = offset_sweep(plan, sweep_points)
    return out


def save_shard(result: dict, folder: Path) -> Path:
    """One grid point's result, written atomically (a resumed build skips it)."""
    arrays = {"index": result["index"], "key": np.asarray(result["key"], float)}
    for m in METHODS:
        r = result[m]
        arrays[f"{m}_ok"] = r["ok"]
        if r["ok"]:
            for f in ("x", "lam_x", "lam_g"):
                arrays[f"{m}_{f}"] = r[f]
            arrays[f"{m}_span"] = r["span"]
            arrays[f"{m}_plan"] = np.frombuffer(r["plan"], dtype=np.uint8)
            if "sweep" in r:
                arrays[f"{m}_sweep_offsets"] = np.asarray(r["sweep"].offsets, float)
                arrays[f"{m}_sweep_errors"] = np.asarray(r["sweep"].apex_errors, float)
    path = folder / f"{result['index']:06d}.npz"
    tmp = folder / f".{result['index']:06d}.tmp.npz"
    np.savez(tmp, **arrays)
    tmp.replace(path)
    return path


def consolidate(folder: Path, n_points: int, config: PlannerConfig, out: Path) -> Path:
    shards = [np.load(folder / f"{i:06d}.npz") for i in range(n_points)]
    data = {
        "format_version": np.int64(FORMAT_VERSION),
        "config_json": np.array(json.dumps(config.to_dict())),
        "keys": np.stack([s["key"] for s in shards]),
        "methods": np.array(METHODS),
    }
    for m in METHODS:
        ok = np.array([bool(s[f"{m}_ok"]) for s in shards])
        data[f"{m}_ok"] = ok
        if not ok.any():
            raise LibraryError(f"no {m} solution at any grid point")
        ref = shards[int(np.flatnonzero(ok)[0])]
        for f in ("x", "lam_x", "lam_g"):
            width = ref[f"{m}_{f}"].shape[0]
            data[f"{m}_{f}"] = np.stack(
                [s[f"{m}_{f}"] if o else np.full(width, np.nan) for s, o in zip(shards, ok)]
            )
        data[f"{m}_span"] = np.array(
            [float(s[f"{m}_span"]) if o else np.nan for s, o in zip(shards, ok)]
        )
        blobs = [s[f"{m}_plan"] if o else np.zeros(0, np.uint8) for s, o in zip(shards, ok)]
        data[f"{m}_plan_blob"] = np.concatenate(blobs)
        data[f"{m}_plan_offsets"] = np.concatenate([[0], np.cumsum([len(b) for b in blobs])])
    tmp = out.with_name(out.name + ".tmp.npz")
    np.savez(tmp, **data)
    tmp.replace(out)
    return out


class GaitLibrary:
    def __init__(self, data: dict, path: str = ""):
        self.path = path
        try:
            self.config = PlannerConfig.from_dict(json.loads(str(data["config_json"])))
            held = methods_held(data)
            _check_arrays(data, held)
        except (KeyError, TypeError, ValueError) as exc:
            raise LibraryError(f"gait library {path or '(new)'}: {exc}") from None
        # Every method this planner knows, then the file's others (kept, never served).
        self.methods = tuple(METHODS) + tuple(m for m in held if m not in METHODS)
        data = dict(data, methods=np.array(self.methods))
        for m in METHODS:
            if m not in held:
                data.update({f"{m}_{f}": a for f, a in _no_entries(len(data["keys"])).items()})
        self._data = data
        self._on_disk = _identity(path) if path else None  # the file as read
        self._index()

    def _index(self) -> None:
        data = self._data
        self.keys = np.asarray(data["keys"], float).reshape(-1, 4)
        if len(self.keys):
            lo, hi = self.keys.min(axis=0), self.keys.max(axis=0)
        else:
            lo, hi = np.zeros(4), np.ones(4)
        self._lo, self._scale = lo, np.where(hi > lo, hi - lo, 1.0)
        self._trees = {}
        for m in METHODS:
            ok = np.flatnonzero(data[f"{m}_ok"])
            self._trees[m] = (ok, cKDTree(self._normalise(self.keys[ok])) if len(ok) else None)

    @classmethod
    def empty(cls, config: PlannerConfig) -> GaitLibrary:
        """A library with no entry yet, for solutions added as they come (add)."""
        data = {
            "format_version": np.int64(FORMAT_VERSION),
            "config_json": np.array(json.dumps(config.with_(method="robust").to_dict())),
            "keys": np.zeros((0, 4)),
            "methods": np.array(METHODS),
        }
        for m in METHODS:
            data.update({f"{m}_{f}": a for f, a in _no_entries(0).items()})
        return cls(data)

    def add(self, method: str, key, raw, plan: Plan) -> None:
        """One more entry: a solution of method for key = (start, goal). New
        arrays, never changed in place, so a save running meanwhile sees a
        consistent library."""
        d = dict(self._data)
        d["keys"] = np.vstack([d["keys"].reshape(-1, 4), np.asarray(key, float)])
        row = {"x": raw.x, "lam_x": raw.lam_x, "lam_g": raw.lam_g}
        blob = np.frombuffer(zlib.compress(json.dumps(plan.to_dict()).encode()), np.uint8)
        for m in self.methods:  # every method's arrays keep one row per key
            mine = m == method
            d[f"{m}_ok"] = np.append(d[f"{m}_ok"], mine)
            for f in ("x", "lam_x", "lam_g"):
                d[f"{m}_{f}"] = _append_row(d[f"{m}_{f}"], row[f] if mine else None)
            span = raw.problem.param(raw.params, "span") if mine else np.nan
            d[f"{m}_span"] = np.append(d[f"{m}_span"], span)
            b = blob if mine else np.zeros(0, np.uint8)
            d[f"{m}_plan_blob"] = np.concatenate([d[f"{m}_plan_blob"], b])
            offsets = d[f"{m}_plan_offsets"]
            d[f"{m}_plan_offsets"] = np.append(offsets, offsets[-1] + len(b))
        self._data = d
        self._index()

    def save(self, path) -> Path:
        """Write the library atomically: a kill during the write leaves the old
        file. The temporary file is created exclusively next to it, under a
        name nobody can know beforehand (so no link planted there is
        followed), and replaces path only if path is still the file this
        library read or last wrote (or, for a new library, still absent):
        LibraryError, and nothing replaced, if another file took its place."""
        path = Path(path)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp.npz", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, **self._data)
            if _identity(path) != self._on_disk:
                raise LibraryError(
                    f"gait library {path}: the file changed since it was read; not overwritten"
                )
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            raise
        self._on_disk = _identity(path)
        return path

    @classmethod
    def load(cls, path) -> GaitLibrary:
        try:
            with np.load(path, allow_pickle=False) as f:
                data = {k: f[k] for k in f.files}
        except (OSError, ValueError) as exc:
            raise LibraryError(f"cannot read gait library {path}: {exc}") from None
        version = data.get("format_version", np.array(-1))
        if version.shape != () or int(version) != FORMAT_VERSION:
            raise LibraryError(
                f"gait library {path}: format version {version.tolist()!r}; "
                f"this planner reads version {FORMAT_VERSION}"
            )
        return cls(data, str(path))

    def check_widths(self, method: str, nx: int, ng: int) -> None:
        """LibraryError unless every solved entry of method is a decision vector
        (and multipliers) of an NLP with nx variables and ng constraints."""
        d = self._data
        if not d[f"{method}_ok"].any():
            return
        got = tuple(d[f"{method}_{f}"].shape[1] for f in ("x", "lam_x", "lam_g"))
        if got != (nx, nx, ng):
            raise LibraryError(
                f"gait library {self.path}: {method} entries have {got[0]} variables and "
                f"{got[2]} constraints; the configured problem has {nx} and {ng}"
            )

    def _normalise(self, pts):
        return (np.asarray(pts, float) - self._lo) / self._scale

    @property
    def bounds(self):
        return self.keys.min(axis=0), self.keys.max(axis=0)

    def __len__(self):
        return len(self.keys)

    def solved(self, method: str) -> int:
        """How many entries hold a solution of method."""
        return int(np.asarray(self._data[f"{method}_ok"]).sum())

    def serves(self, config: PlannerConfig) -> bool:
        """Entries are decision vectors of one NLP: only a request with the same
        structure and disturbance cases can start from them."""
        # A given or a free start leg changes two constraint rows, not the layout
        # of x, g or the parameters: entries of either serve both.
        mine = self.config.with_(method=config.method, fixed_start_leg=config.fixed_start_leg)
        same_cases = mine.cases == config.cases
        return same_cases and mine.structure_key() == config.structure_key()

    def nearest(self, method: str, start, goal, k: int = 2, config=None) -> list:
        """The k entries nearest to (start, goal) (config: unused here, see
        recent.RecentSolutions)."""
        ok, tree = self._trees[method]
        if tree is None:
            return []
        _, idx = tree.query(self._normalise([*start, *goal]), k=min(k, len(ok)))
        return [self.entry(method, int(ok[i])) for i in np.atleast_1d(idx)]

    def entry(self, method: str, i: int) -> LibraryEntry:
        d = self._data
        return LibraryEntry(
            tuple(self.keys[i]),
            d[f"{method}_x"][i],
            d[f"{method}_lam_x"][i],
            d[f"{method}_lam_g"][i],
            float(d[f"{method}_span"][i]),
            i,
        )

    def plan(self, method: str, i: int) -> Plan:
        off = self._data[f"{method}_plan_offsets"]
        blob = self._data[f"{method}_plan_blob"][off[i] : off[i + 1]].tobytes()
        if not blob:
            raise LibraryError(f"no {method} plan at entry {i}")
        return Plan.from_dict(json.loads(zlib.decompress(blob)))
