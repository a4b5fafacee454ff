"""The trade-off sweep: what is run, what is skipped and why, one fresh process per measurement.

The sweep is meshes x kind x max level x error threshold for ADFs, plus per
mesh the dense-grid peer at each level that fits its caps and Blender's Mesh
to SDF Grid at the same voxel sizes. It is finite by construction:

* ``global`` ADFs stop at :attr:`Plan.global_max_level` (6): they refine the
  whole cube, so a level-7 build takes 10-50 s and up to 2M leaves here, and
  in the pilot runs they never reached the Pareto front (the bunny's level-7
  global ADFs had 5-12x the leaves of the boundary ones at the same band
  error, its level-8 one 9x);
* Blender's Mesh to SDF Grid runs at levels 5-9: at 1024 voxels (level 10) the
  peer's four evaluations take ~45 s per mesh here;
* a configuration whose ADF is provably the same as one already measured is
  not built again: a finer threshold that takes the same decisions
  (:func:`same_adf_thresholds`) gets a copy of the row with ``duplicate_of``;
  levels above a build that stopped before its max level are skipped (the
  same ADF; only the band of two finest cells would narrow);
* a build predicted (previous level's leaves x its leaf growth) to have more
  than :attr:`Plan.max_leaves` leaves (about 15 s of build here) is skipped
  with the deeper levels of its series, and a run exceeding
  :attr:`Plan.run_timeout_s` is killed; both are recorded in ``skipped``.
  The cap counts leaves, not seconds, so what is run does not depend on how
  loaded the machine is;
* the dense grid stops at the level whose exact queries would exceed
  :attr:`Plan.dense_cap_s` (queries/s measured at the previous level) or
  :attr:`Plan.dense_max_bytes`;
* :attr:`Plan.budget_s` is a last-resort wall-clock budget for the whole
  sweep; anything after it is skipped and listed.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
KINDS = ("boundary", "surface", "global")


@dataclass(frozen=True)
class Plan:
    """What one sweep measures (see :data:`FULL` and :data:`QUICK`)."""

    meshes: tuple[str, ...]
    levels: tuple[int, ...]
    #: Error thresholds as fractions of the mesh's size (largest bounding-box extent), coarse to fine.
    relative_errors: tuple[float, ...]
    kinds: tuple[str, ...] = KINDS
    global_max_level: int = 6
    max_leaves: int = 1_000_000
    run_timeout_s: float = 240.0
    dense_levels: tuple[int, ...] = (5, 6, 7, 8)
    dense_cap_s: float = 30.0
    dense_max_bytes: int = 1 << 30
    blender_levels: tuple[int, ...] = (5, 6, 7, 8, 9)
    blender_repeats: int = 1
    points: int = 20_000
    pixels: int = 256
    budget_s: float = 50 * 60.0  # a safety net; the caps above keep a full sweep near 35 min


FULL = Plan(
    meshes=("bunny", "spot", "suzanne", "teapot", "sphere", "torus", "plate", "cylinder"),
    levels=(5, 6, 7, 8, 9, 10),
    relative_errors=(1e-3, 1e-4, 1e-5),
)
QUICK = Plan(
    meshes=("suzanne", "sphere"),
    levels=(5, 6),
    relative_errors=(1e-3,),
    global_max_level=6,
    max_leaves=300_000,
    run_timeout_s=60.0,
    dense_levels=(5,),
    dense_cap_s=10.0,
    blender_levels=(5, 6),
    points=5_000,
    pixels=128,
    budget_s=150.0,
)


def _run_json(args: list[str], timeout: float) -> dict | list:
    proc = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        tail = proc.stderr.strip().splitlines()[-3:]
        raise RuntimeError(f"{' '.join(args[2:])} failed: {' | '.join(tail)}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def same_adf_thresholds(row: dict, finer: list[float]) -> list[float]:
    """The finer thresholds that provably build the same ADF as ``row``'s.

    A cell's split decision depends on the threshold only through
    ``estimate > threshold``. Every evaluated cell that stayed a leaf had an
    estimate <= ``max_leaf_error_estimate``, every split cell one above the
    row's threshold; so any threshold in [max_leaf_error_estimate, threshold]
    takes exactly the same decisions (unless the memory budget interfered).
    """
    estimate = row.get("max_leaf_error_estimate")
    if estimate is None or row.get("budget_limited"):
        return []
    out = []
    for t in finer:
        if t >= estimate:
            out.append(t)
        else:
            break
    return out


class Sweep:
    """Runs a :class:`Plan` over mesh paths, collecting rows, peers and skip reasons."""

    def __init__(self, plan: Plan, paths: dict[str, str], log=sys.stderr):
        self.plan, self.paths, self.log = plan, paths, log
        self.rows: list[dict] = []
        self.dense: list[dict] = []
        self.blender: list[dict] = []
        self.field_peers: list[dict] = []
        self.skipped: list[dict] = []
        self.start = time.perf_counter()

    def _over_budget(self) -> bool:
        return time.perf_counter() - self.start > self.plan.budget_s

    def _skip(self, **entry) -> None:
        self.skipped.append(entry)
        print(f"  skip {entry}", file=self.log)

    def _adf(self, name: str, kind: str, level: int, rel: float, error: float) -> dict:
        args = [sys.executable, "-m", "benchmarks.tradeoff.run_one", "adf", self.paths[name], kind, str(level),
                repr(error), "--points", str(self.plan.points), "--pixels", str(self.plan.pixels)]
        t0 = time.perf_counter()
        row = _run_json(args, self.plan.run_timeout_s)
        row.update(name=name, relative_error=rel, run_seconds=time.perf_counter() - t0)
        return row

    def run_adfs(self, name: str, extent: float) -> None:
        """Every kind x level x threshold of one mesh, with the skip rules of the module docstring."""
        plan = self.plan
        for kind in plan.kinds:
            done: dict[tuple[int, float], dict] = {}  # (level, rel) -> row (measured or copied)
            for rel_i, rel in enumerate(plan.relative_errors):
                history: list[dict] = []
                for level in plan.levels:
                    key = dict(name=name, kind=kind, level=level, relative_error=rel)
                    if kind == "global" and level > plan.global_max_level:
                        self._skip(**key, reason=f"global above level {plan.global_max_level}")
                        continue
                    if (level, rel) in done:  # copied from a coarser threshold's identical ADF
                        history.append(done[(level, rel)])
                        continue
                    if history and history[-1]["level_reached"] < history[-1]["max_level"]:
                        self._skip(**key, reason=f"same ADF as level {history[-1]['max_level']}",
                                   same_as_level=history[-1]["max_level"])
                        continue
                    predicted = _predict_leaves(history)
                    if predicted is not None and predicted > plan.max_leaves:
                        self._skip(**key, reason=f"predicted {predicted / 1e6:.1f}M leaves > cap"
                                   f" {plan.max_leaves / 1e6:.1f}M (deeper levels too)", predicted_leaves=predicted)
                        break
                    if self._over_budget():
                        self._skip(**key, reason="sweep budget spent")
                        break
                    try:
                        row = self._adf(name, kind, level, rel, rel * extent)
                    except subprocess.TimeoutExpired:
                        self._skip(**key, reason=f"timed out after {plan.run_timeout_s:.0f}s")
                        break
                    except RuntimeError as exc:
                        self._skip(**key, reason=str(exc)[-300:])
                        break
                    self.rows.append(row)
                    history.append(row)
                    done[(level, rel)] = row
                    print(f"{name:9s} {kind:8s} L{level:<2d} e={rel:.0e} {row['build_wall_seconds']:6.2f}s "
                          f"{row['leaves']:8d} leaves band max {row['error']['band']['max']:.3g}", file=self.log)
                    finer = list(plan.relative_errors[rel_i + 1:])
                    for t in same_adf_thresholds(row, [r * extent for r in finer]):
                        r = finer[[f * extent for f in finer].index(t)]
                        copy = {**row, "relative_error": r, "error_param": t, "duplicate_of": rel}
                        self.rows.append(copy)
                        done[(level, r)] = copy

    def run_dense(self, name: str) -> None:
        plan, rate = self.plan, None
        for level in plan.dense_levels:
            n = ((1 << level) + 1) ** 3
            key = dict(name=name, kind="dense", level=level)
            if 4 * n > plan.dense_max_bytes:
                self._skip(**key, reason=f"{4 * n / 2**20:.0f} MiB > {plan.dense_max_bytes / 2**20:.0f} MiB cap")
                break
            if rate and n / rate > plan.dense_cap_s:
                self._skip(**key, reason=f"predicted {n / rate:.0f}s of exact queries > cap {plan.dense_cap_s:.0f}s",
                           predicted_seconds=n / rate, bytes=4 * n)
                break
            if self._over_budget():
                self._skip(**key, reason="sweep budget spent")
                break
            args = [sys.executable, "-m", "benchmarks.tradeoff.run_one", "dense", self.paths[name], str(level),
                    "--points", str(plan.points), "--pixels", str(plan.pixels)]
            t0 = time.perf_counter()
            try:
                row = _run_json(args, plan.run_timeout_s)
            except (subprocess.TimeoutExpired, RuntimeError) as exc:
                self._skip(**key, reason=str(exc)[-300:])
                break
            row.update(name=name, run_seconds=time.perf_counter() - t0)
            rate = row["queries_per_second"]
            self.dense.append(row)
            print(f"{name:9s} dense    L{level:<2d} {row['build_wall_seconds']:6.2f}s band max "
                  f"{row['error']['band']['max']:.3g}", file=self.log)

    def run_blender(self, name: str) -> None:
        plan = self.plan
        if self._over_budget():
            self._skip(name=name, kind="blender", reason="sweep budget spent")
            return
        args = [sys.executable, "-m", "benchmarks.tradeoff.blender", self.paths[name],
                "--levels", ",".join(map(str, plan.blender_levels)), "--repeats", str(plan.blender_repeats),
                "--points", str(plan.points)]
        try:
            peers = _run_json(args, 20 * plan.run_timeout_s)
        except (subprocess.TimeoutExpired, RuntimeError) as exc:
            self._skip(name=name, kind="blender", reason=str(exc)[-300:])
            return
        for p in peers["blender"]:
            p["name"] = name
            self.blender.append(p)
        for p in peers["field_peers"]:
            p["name"] = name
            self.field_peers.append(p)
        print(f"{name:9s} Mesh to SDF Grid and OpenVDB levels {plan.blender_levels} done", file=self.log)


def _predict_leaves(history: list[dict]) -> float | None:
    """Next level's leaves: the last level's times its growth over the level before (x8 if only one is known)."""
    if not history:
        return None
    last = history[-1]
    growth = 8.0
    if len(history) >= 2 and history[-2]["leaves"] > 0:
        growth = max(1.0, last["leaves"] / history[-2]["leaves"])
    return last["leaves"] * growth
