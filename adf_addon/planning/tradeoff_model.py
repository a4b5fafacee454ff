"""Pick ADF settings for a target error, and predict what they cost, from quick coarse builds.

``suggest(mesh, target_error, max_memory_mb)`` answers "which kind, max level
and error threshold give me this accuracy, and how much memory will it take?"
without building the final ADF. ``docs/benchmarks/tradeoff.md`` measured what
it predicts; its "Model check" section compares the two on every mesh.

* **Error.** The band max error (``core.stats.measure_error``'s ``band``:
  within two finest cells of the surface) is set by the max level once the
  threshold is below it. The model builds boundary ADFs of levels 5 and 6
  with threshold 0 (every surface cell refined) and measures their band max
  error at 100k fresh points (the CLI's default measure). Beyond them it
  assumes the error halves per level: the sweep found creases and open rims
  converging at that rate, and faceted smooth meshes stalling after a fast
  first step once cells are smaller than the facets, so nothing faster is
  safe. Open meshes (edges of one face) never go below 2 finest cells: the
  winding number flips sign across a hole's cap and a trilinear cell
  straddling the flip is off by up to 2|d|. Where the threshold t binds,
  the measured maximum is about ``KAPPA`` x t (the estimate sees 19
  points), so the prediction of (level L, threshold t) is
  ``max(floor(L), KAPPA * t)``.
* **Cells.** A cell splits when its error estimate (max |exact - trilinear|
  at its 19 test points) exceeds the threshold. For a sample of the level-6
  surface cells the model computes that estimate and their parents', so
  every sampled lineage carries its own shrink per level (smooth regions
  ~4x, creases ~2x, cells inside one flat facet: at once to 0, the caps of
  open meshes ~1x). Level by level it counts the candidate cells (surface
  cells multiply by the growth measured between levels 5 and 6) whose
  lineage's scaled estimate still exceeds the threshold. A surface ADF adds,
  per split cell whose estimate is large against its edge, the extra cells
  the seed's rule refines next to it, at the rate measured on a level-6
  surface ADF. Leaves, samples and bytes follow (73 B per leaf + 12 B per
  sample resident, as ``stats`` counts them; the builder's budget counts
  cells and cached samples).

On the sweep's 8 meshes the measured leaves were 0.1-1.4x the predicted
ones (median ~0.9), and the measured band max error at most 1.02x the
predicted one. The probes cost two level-6 builds and ~450k exact queries
(1-9 s on a 2-core machine). Pure numpy + the core; no bpy, no GL. It sits in
``planning/``, above the builder, because its probes are builds.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..core import lattice
from ..core.build import build, cubic_domain
from ..core.crossing import leaf_crossing
from ..core.distance import SignedDistance
from ..core.errors import ParameterError
from ..core.mesh import Mesh
from ..core.params import BYTES_PER_CACHED_SAMPLE, BYTES_PER_CELL, DEFAULT_MAX_MEMORY_MB, BuildParams
from ..core.sampling import sample
from ..core.stats import band_points
from ..core.threshold import split_threshold
from ..core.tolerance import tol

#: Probe levels: coarse enough to be quick, fine enough to be in the asymptotic regime on typical meshes.
PROBE_LEVELS = (5, 6)
#: Measured band max error is about this multiple of the threshold where the threshold binds.
KAPPA = 1.4
#: Suggestions aim at target / MARGIN: random-point maxima and the extrapolation both scatter.
MARGIN = 1.5
#: Beyond the probes the band max error falls by 2^P per level, P fitted and clipped to this range.
#: Smooth surfaces converge with P = 2 at first, but the sweep found faceted ones stalling once cells
#: are smaller than the facets and real meshes (creases, open rims) at P ~ 1: so at most 1.
SLOPE_RANGE = (1.0, 1.0)
#: Open meshes: the winding number flips sign across a hole's cap, and a trilinear cell straddling the
#: flip is off by up to 2|d|; within the band (|d| <= 2 cells) the sweep measured band maxima up to
#: 2 finest cells on the bunny, suzanne and the teapot at every level, so that is their floor.
OPEN_RIM_CELLS = 2.0
#: Levels coarser than the probes (only reached under a max-level ceiling): error growth per level.
COARSER_GROWTH = 4.0
#: Samples per leaf of deep ADFs (T-junction corners raise it above a coarse probe's ratio).
MIN_SAMPLES_PER_LEAF = 1.6
#: Per-lineage error reduction per level is clipped to this range (1: no convergence, 4: smooth).
SHRINK_RANGE = (1.0, 4.0)
#: A surface ADF splits a non-crossing child when the parent's estimate reaches 10% of the child's
#: smallest |sample| (>= its half diagonal): estimate >= 0.1 * sqrt(3)/2 * edge/2 of the parent.
SURFACE_RATIO = 0.1 * math.sqrt(3.0) / 4.0
#: Cells whose test points are evaluated per probe level (a random sample; counts are rescaled).
ESTIMATE_CELLS = 6000
#: The kinds the model chooses from, in order of preference (see :func:`suggest`).
KINDS = ("boundary", "surface")
GRID_LEVEL = 6  # the GPU ``grid`` layout's index level (adf_addon.gpu default)

# The 19 test points of a cell (all of its 3x3x3 half-lattice but the 8 corners) and their trilinear weights.
_GRID = np.array([[a, b, c] for c in range(3) for b in range(3) for a in range(3)], dtype=np.float64) / 2.0
_TEST = _GRID[~np.all(_GRID != 0.5, axis=1)]
_WEIGHTS = np.prod(np.where(lattice.CORNER_OFFSETS[None, :, :] == 1, _TEST[:, None, :], 1.0 - _TEST[:, None, :]),
                   axis=2)  # (19, 8)


@dataclass
class Probe:
    """What the coarse builds of one mesh measured (see the module docstring).

    Attributes:
        size: the ADF cube edge (mesh units).
        band_max: probe level -> measured band max error (mesh units).
        slope: log2 of the per-level error reduction used beyond the probes.
        splits: level -> cells that split with threshold 0, for levels below the last probe level.
        crossing: surface (crossing) leaves at the last probe level.
        growth: crossing cells per level, ratio of the last two probe levels.
        estimates: (m,) error estimates of a sample of the last probe level's surface cells.
        parent_estimates: (m,) those of their parents.
        shrink: (m,) their parents' estimates over theirs (per lineage, clipped to ``SHRINK_RANGE``).
        samples_per_leaf, queries_per_leaf: of the deepest probe (for bytes and the build's cache).
        open_edges: edges of the mesh (vertices welded by position) used by one face only.
        surface_extra: extra cells of a surface ADF per split cell whose estimate is at least
            ``SURFACE_RATIO`` of its edge, fitted on the last probe level.
        seconds: wall time of the probing.
    """

    size: float
    band_max: dict
    slope: float
    splits: dict
    crossing: int
    growth: float
    estimates: np.ndarray
    parent_estimates: np.ndarray
    shrink: np.ndarray
    samples_per_leaf: float
    queries_per_leaf: float
    open_edges: int
    surface_extra: float
    seconds: float


def _band_max(adf, distance: SignedDistance, n: int, rng: np.random.Generator) -> float:
    """Band max error of ``adf`` at ``n`` fresh points, drawn as ``core.stats.measure_error`` draws them."""
    width = 2.0 * adf.finest_cell
    pts = band_points(distance, width, n, rng)
    pts = pts[np.all((pts >= adf.origin) & (pts <= adf.origin + adf.size), axis=1)]
    exact = distance.signed(pts)
    keep = np.abs(exact) <= width
    return float(np.abs(sample(adf, pts[keep]) - exact[keep]).max()) if keep.any() else 0.0


def _estimate_at(adf, distance: SignedDistance, level: int, coord: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Error estimates (max |exact - trilinear| at the 19 test points, as the builder computes them) of
    cells of ``level`` with integer coordinates (m, 3) and corner values (m, 8)."""
    h = adf.size / (1 << level)
    pts = adf.origin + (coord[:, None, :] + _TEST[None]) * h  # (m, 19, 3)
    exact = distance.signed(pts.reshape(-1, 3)).reshape(len(coord), len(_TEST))
    return np.abs(exact - corners @ _WEIGHTS.T).max(axis=1)


def _lineages(adf, distance: SignedDistance, level: int, rng: np.random.Generator):
    """For a random sample of the crossing leaves at ``level`` (the deepest level of ``adf``): their error
    estimates, their parents' estimates, and how many crossing leaves that level has.

    The parent's corners are exact samples too (they are lattice points of the child level), read
    from the reconstruction at the parent's corner positions.
    """
    idx = np.flatnonzero(leaf_crossing(adf) & (adf.leaf_level == level))
    count = len(idx)
    if count > ESTIMATE_CELLS:
        idx = rng.choice(idx, ESTIMATE_CELLS, replace=False)
    coord = adf.leaf_coord[idx]
    own = _estimate_at(adf, distance, level, coord, adf.leaf_corner_values()[idx].astype(np.float64))
    parent = coord >> 1
    h = adf.size / (1 << (level - 1))
    corner_pts = adf.origin + (parent[:, None, :] + lattice.CORNER_OFFSETS[None]) * h  # (m, 8, 3)
    parent_corners = sample(adf, corner_pts.reshape(-1, 3)).reshape(len(idx), 8)
    up = _estimate_at(adf, distance, level - 1, parent, parent_corners)
    return own, up, count


def probe(mesh: Mesh, distance: SignedDistance | None = None, n_points: int = tol.error_points, seed: int = 0,
          surface: bool = True) -> Probe:
    """Coarse builds of ``mesh`` and what they measure (see the module docstring)."""
    t0 = time.perf_counter()
    distance = distance or SignedDistance(mesh)
    rng = np.random.default_rng(seed)
    adfs = {lv: build(mesh, BuildParams(kind="boundary", max_level=lv, error=0.0), distance=distance)
            for lv in PROBE_LEVELS}
    band = {lv: _band_max(adf, distance, n_points, rng) for lv, adf in adfs.items()}
    top, prev = PROBE_LEVELS[-1], PROBE_LEVELS[-2]
    deepest = adfs[top]
    # Never more optimistic than the last probe step, nor than the physical range.
    fit = -np.polyfit(list(band), np.log2(np.maximum(list(band.values()), 1e-300)), 1)[0]
    last = math.log2(max(band[prev], 1e-300) / max(band[top], 1e-300))
    slope = float(np.clip(min(fit, last), *SLOPE_RANGE))

    cells = deepest.cells_per_level()
    splits = {lv: cells[lv + 1] / 8.0 for lv in range(top)}
    own, up, c_top = _lineages(deepest, distance, top, rng)
    # Each lineage keeps its own rate: smooth regions shrink ~4x per level, creases ~2x,
    # the winding-number caps of open meshes not at all.
    shrink = np.clip(up / np.maximum(own, 1e-300), *SHRINK_RANGE)
    c_prev = int(np.count_nonzero(leaf_crossing(adfs[prev]) & (adfs[prev].leaf_level == prev)))
    growth = float(np.clip(c_top / max(c_prev, 1), 1.0, 6.0))

    p = Probe(
        size=deepest.size, band_max=band, slope=slope, splits=splits, crossing=c_top, growth=growth,
        estimates=own, parent_estimates=up, shrink=shrink,
        samples_per_leaf=max(deepest.sample_count / deepest.leaf_count, MIN_SAMPLES_PER_LEAF),
        queries_per_leaf=(deepest.info.get("exact_queries") or deepest.sample_count) / deepest.leaf_count,
        open_edges=open_edges(mesh), surface_extra=0.0, seconds=0.0,
    )
    if surface:
        # Extra cells of a surface ADF per split cell whose estimate is large against its size (see _levels).
        s = build(mesh, BuildParams(kind="surface", max_level=top, error=0.0), distance=distance)
        extra = sum(s.cells_per_level()) - sum(cells)
        _, near = _levels(p, top, 0.0)
        p.surface_extra = max(0.0, extra / sum(near)) if sum(near) > 0 else 0.0
    p.seconds = time.perf_counter() - t0
    return p


def open_edges(mesh: Mesh) -> int:
    """Edges used by a single face once coincident vertices are welded (0 for a closed mesh).

    Welding first: meshes split at UV seams (spot) are open by index but closed in space.
    """
    _, inverse = np.unique(mesh.vertices, axis=0, return_inverse=True)
    f = inverse.reshape(-1)[mesh.faces]
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return int(np.count_nonzero(counts == 1))


def error_floor(p: Probe, level: int) -> float:
    """Predicted band max error (mesh units) of a level-``level`` ADF whose threshold does not bind.

    Measured at the probe levels (100k points, so the maximum is stable to
    ~30%); beyond them the most pessimistic extrapolation from any probe
    level, capped by the deepest measurement; for open meshes never below
    ``OPEN_RIM_CELLS`` finest cells. Non-increasing in ``level``.
    """
    rim = OPEN_RIM_CELLS * p.size / (1 << level) if p.open_edges else 0.0
    top = max(p.band_max)
    if level > top:
        # Every probe level's extrapolation, the most pessimistic one: a fast first step (5 -> 6 on the
        # sphere and the torus) is followed by a stall once cells get smaller than the facets. Capped
        # by the deepest measurement, so a deeper level never looks worse than a coarser one.
        envelope = max(e * 2.0 ** (-p.slope * (level - lv)) for lv, e in p.band_max.items())
        return max(min(p.band_max[top], envelope), rim)
    # At the probe levels: never below a deeper probe's measurement (maxima scatter).
    measured = max(e for lv, e in p.band_max.items() if lv >= level)
    first = min(p.band_max)
    if level < first:
        # Coarser than any probe (a user's low max-level ceiling): assume the error grows as fast as a
        # smooth surface's does (4x per level), the pessimistic direction here, capped by the cube.
        measured = min(measured * COARSER_GROWTH ** (first - level), p.size)
    return max(measured, rim)


def _levels(p: Probe, max_level: int, threshold: float) -> tuple[list[float], list[float]]:
    """Per level below ``max_level``: the predicted boundary-ADF splits, and how many of them have an
    estimate of at least ``SURFACE_RATIO`` x their edge (those make a surface ADF refine neighbours).

    Levels above the probe's parents are taken to split entirely (few cells; their estimates cannot
    be extrapolated upwards: a coarse cell holds features its descendants do not); the parents' own
    estimates decide the level before the last probe level; deeper, each lineage shrinks at its rate.
    """
    top = PROBE_LEVELS[-1]
    split, near = [], []
    for level in range(max_level):
        edge = SURFACE_RATIO * p.size / (1 << level)
        if level < top - 1:
            candidates, splits = p.splits.get(level, 0.0), np.ones(len(p.estimates), dtype=bool)
            large = p.parent_estimates >= SURFACE_RATIO * p.size / (1 << (top - 1))
        else:
            if level == top - 1:
                candidates, scaled = p.splits.get(level, 0.0), p.parent_estimates
            else:
                candidates = p.crossing * p.growth ** (level - top)
                scaled = p.estimates / p.shrink ** float(level - top)  # each lineage at its own rate
            splits = scaled > threshold
            large = scaled >= edge
        split.append(candidates * float(np.mean(splits)))
        near.append(candidates * float(np.mean(splits & large)))
    return split, near


def predict(p: Probe, kind: str, max_level: int, threshold: float) -> dict:
    """Predicted leaves, cells, bytes and band max error of an ADF (kind, max level, threshold)."""
    if kind not in KINDS:
        raise ParameterError(f"the model predicts kinds {', '.join(KINDS)}, got {kind!r}")
    # The builder splits above a calibrated fraction of the threshold (core/threshold.py: the threshold is a
    # promise), so cells and the binding error follow that effective split threshold.
    effective = split_threshold(threshold)
    split, near = _levels(p, max_level, effective)
    extra = p.surface_extra * sum(near) if kind == "surface" else 0.0
    cells = 1.0 + 8.0 * sum(split) + extra
    leaves = 1.0 + 7.0 * sum(split) + extra * 7.0 / 8.0
    samples = leaves * p.samples_per_leaf
    g = min(max_level, GRID_LEVEL)
    hashed = 8.0 * sum(split[g:]) + extra  # cells deeper than the grid level (extras: mostly deep)
    return {
        "leaves": int(round(leaves)),
        "cells": int(round(cells)),
        "samples": int(round(samples)),
        "resident_bytes": int(73 * leaves + 12 * samples + 32),
        "stored_bytes": int(leaves + 4 * samples + 32),
        "gpu_bytes": int(32 * leaves + 16 * hashed / 0.5 + 8 * 8**g),
        "build_bytes": int(BYTES_PER_CELL * cells + BYTES_PER_CACHED_SAMPLE * p.queries_per_leaf * leaves),
        "error": max(error_floor(p, max_level), KAPPA * effective),
    }


def threshold_for(target_error: float) -> float:
    """Subdivision threshold (mesh units) aimed at a measured max error of ``target_error``.

    ``target / (MARGIN * KAPPA)``: where the threshold binds, the measured
    maximum is about ``KAPPA`` x it, and ``MARGIN`` covers the scatter.
    """
    return target_error / (MARGIN * KAPPA)


def suggest(mesh: Mesh, target_error: float, max_memory_mb: float = DEFAULT_MAX_MEMORY_MB,
            kinds=KINDS, distance: SignedDistance | None = None, probe_result: Probe | None = None,
            max_level: int | None = None) -> dict:
    """Settings that reach ``target_error`` (band max error, mesh units) within ``max_memory_mb``.

    The threshold is ``target / (MARGIN * KAPPA)`` (a larger one would let
    cells above the target stay leaves; a smaller one only adds cells) and
    the max level the shallowest whose predicted error floor is within
    ``target / MARGIN``. Of ``kinds`` (default: boundary, then surface), the
    first whose predicted build memory fits is chosen. The trade-off report
    found boundary ADFs reaching the same band error with fewer cells (median
    1/1.26) and tracing in fewer iterations (1/1.18) at the same silhouette
    IoU and depth error on every mesh; ask for ``kinds=("surface",)`` when the
    field is used away from the surface (iso offsets, ambient occlusion),
    where only surface ADFs bound the error (10% of |d|). If none fits, the
    deepest level that fits is returned with ``meets_target: False``.

    Args:
        mesh: the mesh (validated :class:`Mesh`).
        target_error: wanted band max error in mesh units (> 0).
        max_memory_mb: memory budget in MiB, counted as the builder's budget
            counts it (``BuildParams.max_memory_mb``: ADF cells plus the
            build's sample cache), so the same value can be passed to the build.
        kinds: candidate kinds in order of preference (from ``boundary``, ``surface``).
        distance: a prebuilt :class:`SignedDistance` of ``mesh`` (reused by the probes).
        probe_result: a previous :func:`probe` of this mesh (skips the probe builds).
        max_level: the deepest level allowed (default ``tol.max_level_ceiling``);
            if its predicted error misses the target, it is returned with
            ``meets_target: False``.

    Returns:
        dict with ``kind``, ``max_level``, ``error`` (the threshold, mesh
        units: ``BuildParams(kind=..., max_level=..., error=...)``),
        ``predicted_bytes`` (resident bytes of the built ADF, as
        ``stats.summary``'s ``bytes_resident``), ``predicted_error`` (band max
        error, mesh units), plus ``meets_target``, ``predicted_leaves``,
        ``predicted_stored_bytes``, ``predicted_gpu_bytes`` (``grid`` layout,
        no normal texture), ``predicted_build_bytes``, ``probe_seconds`` and
        ``alternatives`` (the same for every candidate kind).
    """
    if not (isinstance(target_error, (int, float)) and math.isfinite(target_error) and target_error > 0):
        raise ParameterError(f"target_error must be a positive finite number, got {target_error!r}")
    if not (isinstance(max_memory_mb, (int, float)) and max_memory_mb > 0):
        raise ParameterError(f"max_memory_mb must be positive, got {max_memory_mb!r}")
    kinds = tuple(kinds)
    ceiling = tol.max_level_ceiling if max_level is None else int(max_level)
    if not 0 <= ceiling <= tol.max_level_ceiling:
        raise ParameterError(f"max_level must be in 0..{tol.max_level_ceiling}, got {max_level!r}")
    p = probe_result or probe(mesh, distance, surface="surface" in kinds)
    budget = max_memory_mb * 1024 * 1024
    threshold = threshold_for(target_error)
    # Shallowest level whose floor meets the target (the first probe level at least: coarser ones are not measured).
    # A ceiling below the probes: the ceiling itself, predicted pessimistically by error_floor.
    level = next((lv for lv in range(PROBE_LEVELS[0], ceiling + 1)
                  if error_floor(p, lv) <= target_error / MARGIN), ceiling)
    options = []
    for kind in kinds:
        lv = level
        pred = predict(p, kind, lv, threshold)
        while pred["build_bytes"] > budget and lv > min(PROBE_LEVELS[0], ceiling):
            lv -= 1
            pred = predict(p, kind, lv, threshold)
        options.append(_result(kind, lv, threshold, pred, target_error, budget, p))
    fitting = [o for o in options if o["meets_target"]]
    best = fitting[0] if fitting else min(options, key=lambda o: o["predicted_error"])
    return {**best, "alternatives": options}


def _result(kind, level, threshold, pred, target, budget, p: Probe) -> dict:
    fits = pred["build_bytes"] <= budget
    return {
        "kind": kind,
        "max_level": int(level),
        "error": float(threshold),
        "predicted_bytes": pred["resident_bytes"],
        "predicted_error": float(pred["error"]),
        "meets_target": bool(fits and pred["error"] <= target),
        "predicted_leaves": pred["leaves"],
        "predicted_stored_bytes": pred["stored_bytes"],
        "predicted_gpu_bytes": pred["gpu_bytes"],
        "predicted_build_bytes": pred["build_bytes"],
        "probe_seconds": p.seconds,
    }


def domain_size(mesh: Mesh) -> float:
    """Edge of the cube an ADF of ``mesh`` spans (for relative targets: ``target = fraction * size``)."""
    return cubic_domain(mesh, tol.domain_padding)[1]
