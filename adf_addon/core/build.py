"""Breadth-first, vectorised construction of global, boundary and surface ADFs.

One level at a time, over whole arrays of cells:

1. classify each cell: *crossing* if the surface may pass through it (a
   corner sample changes sign, or the smallest |corner| is within half the
   cell diagonal — the distance is 1-Lipschitz, so a farther cell cannot hold
   the surface);
2. choose the cells to *evaluate*: their 19 test points (centre, 6 face
   centres, 12 edge midpoints — exactly the children's new corners, so no
   exact query is wasted when the cell splits) are queried through the shared
   sample cache, and the error estimate is the largest difference between the
   exact distance and the cell's trilinear reconstruction there (Frisken et
   al. 2000);
3. split:

   * ``global``: every cell whose estimate exceeds the threshold;
   * ``boundary``: crossing cells whose estimate exceeds the threshold and
     that have a crossing child; other cells stay leaves unevaluated;
   * ``surface`` (the seed's variant): crossing cells as for ``boundary``; a
     non-crossing cell stays a leaf only if its parent's estimate is below
     ``surface_tolerance`` times its own smallest |sample|, otherwise it
     splits, so the error anywhere is proportional to the distance.

A memory budget is checked *before* each level's queries against the worst
case of that level (every evaluated cell splitting); if it does not fit, only
the cells with the largest parent error are evaluated and the rest stay
leaves, and the ADF records that the budget, not the threshold, stopped it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import lattice
from . import threshold as threshold_rule
from .adf import ADF
from .ceiling import LevelCeiling
from .crack_free import constrain_t_junctions
from .distance import SignedDistance
from .errors import BudgetError, ParameterError
from .mesh import Mesh
from .params import BYTES_PER_CACHED_SAMPLE, BYTES_PER_CELL, BYTES_PER_FACE, BuildParams
from .rims import RimReach, rim_reach
from .sample_cache import CORNER27 as _CORNER27
from .sample_cache import GRID27 as _GRID27
from .sample_cache import TEST27 as _TEST27
from .sample_cache import SampleCache
from .sampling import trilinear_weights
from .sheets import attach_side_masks, resolve_thickness, sheet_field
from .threshold import report as threshold_report
from .threshold import split_threshold
from .tolerance import tol

#: (19, 8) weights of a cell's corners reconstructing its 19 test points.
_PREDICT = trilinear_weights(_GRID27[_TEST27] / 2.0)
#: (8 children, 8 corners) index into the 27 grid of each child's corner.
_CHILD_CORNER27 = np.array(
    [
        [int(np.flatnonzero(np.all(_GRID27 == co + cc, axis=1))[0]) for cc in lattice.CORNER_OFFSETS]
        for co in lattice.CORNER_OFFSETS
    ]
)

ProgressFn = Callable[[str, float], None]


def _absmin_or_negative(corner_values: np.ndarray) -> np.ndarray:
    """(...,) the smallest |corner| of cells with (..., 8) corner values whose signs agree; < 0 where they change.

    Two reductions instead of three: where all corners are >= 0 it is their
    minimum, where all are <= 0 minus their maximum, both exactly the smallest
    |value|; a sign change gives a negative number, so "crossing" is one
    comparison (a sign change or a corner within the half diagonal) and the
    surface rule, which reads it only for non-crossing cells, sees the exact
    smallest |value|.
    """
    return np.maximum(corner_values.min(axis=-1), -corner_values.max(axis=-1))


def _crossing(corner_values: np.ndarray, half_diag: float) -> np.ndarray:
    """(...,) bool: may the zero level cross cells with (..., 8) corner values?"""
    return _absmin_or_negative(corner_values) <= half_diag


def _window_pairs(grid: np.ndarray, reduce) -> np.ndarray:
    """(m, 2, 2, 2) ``reduce`` over the 2x2x2 windows of (m, 3, 3, 3) grids: each child's 8 corners."""
    g = reduce(grid[..., :2], grid[..., 1:])
    g = reduce(g[:, :, :2], g[:, :, 1:])
    return reduce(g[:, :2], g[:, 1:])


def _children_absmin_or_negative(values27: np.ndarray) -> np.ndarray:
    """(m, 8) :func:`_absmin_or_negative` of the 8 children of cells with 27-grid values (m, 27).

    The 27 grid is (z, y, x) when reshaped to (3, 3, 3), so a child's corners are a 2x2x2 window
    and the windows' (z, y, x) order is the child order (dx + 2dy + 4dz): min and max by three
    pairwise passes each, never the (m, 64) gather of the children's corners.
    """
    grid = values27.reshape(-1, 3, 3, 3)
    low = _window_pairs(grid, np.minimum).reshape(-1, 8)
    high = _window_pairs(grid, np.maximum).reshape(-1, 8)
    return np.maximum(low, -high)


def _split_by_children(kind, children_absmin, err, exceeds, surface_tolerance, child_half_diag, crossing_self=None):
    """(m,) bool: must boundary/surface cells with estimates (m,) split?

    ``children_absmin`` (m, 8): :func:`_children_absmin_or_negative` of the cells' 27 grids;
    ``exceeds`` (m,) bool: the threshold test's verdict on each cell (:func:`_exceeds`).

    The children's corners are known from the 27 grid, so the decision is
    taken per child and a cell splits if any child must be kept: a crossing
    child when the cell fails the threshold test (both kinds); for
    surface ADFs also a non-crossing child unless the parent's estimate is
    below ``surface_tolerance`` times that child's smallest |sample| (the
    seed's rule, which makes the error proportional to the distance).
    """
    absmin = children_absmin  # exact smallest |sample| of non-crossing children
    crossing = absmin <= child_half_diag
    if kind == "boundary":
        keep_child = crossing & exceeds[:, None]
    else:
        keep_child = np.where(crossing, exceeds[:, None], err[:, None] >= surface_tolerance * absmin)
    split = keep_child.any(axis=1)
    if crossing_self is not None and threshold_rule.PROMISE_NEAR_SURFACE:
        # The threshold is promised near the surface: a crossing cell above it splits even when none of
        # its children crosses (they are still within its half diagonal of the surface).
        split |= crossing_self & exceeds
    return split


def _exceeds(err, threshold, doubtful, second_look):
    """(m,) bool: the threshold test of cells with 19-point estimates ``err`` (m,) (``threshold``: one, or (m,)).

    Above ``threshold`` a cell fails; at or below :func:`.threshold.split_threshold` it passes. In between
    (the kinks a 19-point estimate may miss, core/threshold.py) the cells marked ``doubtful`` (m,) get a
    second look: ``second_look(indices) -> (k,)`` their error at 8 more points, and they fail when the
    larger of the two estimates exceeds :data:`.threshold.DENSE_MARGIN` of the threshold.
    """
    exceeds = err > split_threshold(threshold)
    threshold = np.broadcast_to(threshold, err.shape)  # one per cell where a level ceiling scales it
    if threshold_rule.DENSE_MARGIN is None or not (threshold > 0).any():
        return exceeds
    look = np.flatnonzero(exceeds & (err <= threshold) & doubtful)
    if len(look):
        dense = np.maximum(err[look], second_look(look))
        exceeds[look] = dense > threshold_rule.DENSE_MARGIN * threshold[look]
    return exceeds


def _distinct_samples(levels, coords, parent_coords, last_level, L):
    """The ADF's distinct samples: ``(keys (S,) sorted, corner (N, 8) int32, first (S,))``.

    ``levels`` (N',) and ``coords`` (N', 3) are the leaves above the last level, in emission order;
    the last level's leaves are the 8 children (corner order) of each of the cells ``parent_coords``
    (g, 3). Rows of ``corner`` follow the same order: the N' leaves, then the last level's 8 g.
    ``first`` indexes the flat concatenation of the N' leaves' 8 corners and the g parents' 27 grids:
    every point naming a key holds that key's one sample, so any per-point array (values, margins)
    laid out that way gives the samples' by ``[first]``.
    """
    s = 1 << (L - last_level)  # a last-level cell's span, half its parent's
    head = lattice.corner_keys(levels, coords, L).reshape(-1)
    tail = lattice.sample_keys(parent_coords * (2 * s), L)[:, None] + s * lattice.sample_keys(_GRID27, L)[None, :]
    keys, first, inverse = lattice.unique_keys(np.concatenate([head, tail.reshape(-1)]), lattice.key_bits(L),
                                               overwrite=True)
    corner = np.concatenate([
        inverse[: len(head)].reshape(-1, 8),
        inverse[len(head):].reshape(-1, 27)[:, _CHILD_CORNER27].reshape(-1, 8),
    ]).astype(np.int32, copy=False)
    return keys, corner, first


def _snapshot(setup: _Setup, params: BuildParams, leaves: _Leaves, level: int, cells: _Cells) -> ADF:
    """The octree built so far as an ADF of max level ``level``: the leaves emitted above it and the level's
    ``cells`` as leaves, with sheet leaves. A preview, not the ADF a build at that max level would give (nor
    meant to be: the last level's settings and field)."""
    L = setup.L
    levels = np.concatenate(leaves.levels + [np.full(len(cells.coords), level, dtype=np.uint8)])
    cell_coords = np.concatenate(leaves.coords + [cells.coords])
    values = np.concatenate([v.astype(np.float32) for v in leaves.values] + [cells.corner_values.astype(np.float32)])
    starts = np.concatenate(leaves.starts) >> (3 * (L - level))  # on the level's lattice
    order = lattice.argsort_distinct(np.concatenate([starts, cells.morton]), 3 * level)
    levels, cell_coords, values = levels[order], cell_coords[order], values[order]
    keys, corner, first = lattice.distinct_corners(levels, cell_coords, level, return_first=True)
    info = {"threshold": setup.threshold, "level_reached": int(level), "budget_limited": False, "warnings": [],
            "exact_queries": len(setup.cache), "preview_of": int(L), "seconds": {}}
    adf = ADF(setup.origin, setup.size, level, params.kind, levels, values.reshape(-1)[first],
              {**params.to_dict(), "max_level": int(level)}, info, derived=(cell_coords, keys, corner))
    attach_side_masks(adf, setup.field)
    return adf


def _check_max_level(adf: ADF, threshold: float, kind: str, warnings: list, field) -> None:
    """Record in ``adf.info["threshold_unmet"]`` the max-level leaves predicted to miss the threshold.

    No exact query, except the sheet-shell distance at leaves predicted above the threshold (to tell the
    shell's expected fold on a sheet from a real miss).
    """
    near = getattr(field, "near_sheet", None)
    found = threshold_report(adf, threshold, kind, near_sheet=near and (lambda p: near(p, adf.finest_cell)))
    adf.info["threshold_unmet"] = found
    # Warn only where the prediction itself exceeds the threshold; "not promised" (above the
    # prediction's safety margin) is in the stats, which is most max-level surface leaves of a tight threshold.
    if found["likely_missed_leaves"]:
        warnings.append(
            f"max_level {adf.max_level} stops {found['likely_missed_leaves']:,} leaves from meeting the error"
            f" threshold {threshold:.3g} (predicted error up to {found['max_predicted_error']:.3g}): raise"
            " max_level or the threshold"
        )


def check_tree_budget(faces: int, params: BuildParams) -> int:
    """Bytes the distance trees of ``faces`` triangles need; BudgetError if the budget cannot hold them.

    Call it before building a :class:`SignedDistance` (seconds and hundreds of
    MiB for a million triangles) so a refused mesh costs nothing.
    """
    tree_bytes = BYTES_PER_FACE * faces
    if tree_bytes > params.max_memory_bytes:
        raise BudgetError(
            f"a mesh of {faces:,} triangles needs about {tree_bytes / 2**20:.0f} MiB for its distance"
            f" trees, more than the {params.max_memory_mb:g} MiB memory budget: raise the budget or decimate the mesh"
        )
    return tree_bytes


def cubic_domain(mesh: Mesh, padding: float) -> tuple[np.ndarray, float]:
    """Cube around the mesh: ``(origin (3,) float64, size)``.

    The largest extent, padded by ``padding`` on each side; a flat or
    point-like mesh still gets a cube large enough for float32 cells.
    """
    lo, hi = mesh.bounds
    extent = float((hi - lo).max())
    magnitude = float(np.abs(np.concatenate([lo, hi])).max())
    size = max(
        extent * (1.0 + 2.0 * padding),
        tol.min_domain_relative * magnitude,
        tol.min_domain_absolute,
    )
    center = (lo + hi) / 2.0
    return center - size / 2.0, size


@dataclass
class _Setup:
    """What a build samples and where: the cubic domain, its lattice, the threshold, the field and its cache."""

    origin: np.ndarray
    size: float
    L: int
    threshold: float
    thickness: float
    field: SignedDistance
    sheets: object
    cache: SampleCache
    tree_bytes: int
    warnings: list
    t_tree: float
    t_start: float
    t_sheets: float
    oracle_seconds: dict
    ceiling: LevelCeiling | None
    #: The sheets' boundary edges (core/rims.py), None without sheets or rims: cells holding one split.
    rims: RimReach | None = None


def _setup(mesh: Mesh, params: BuildParams, distance: SignedDistance, reuse, ceiling) -> _Setup:
    """Check the settings against the budget and the float32 samples; find the domain, the field, the cache."""
    tree_bytes = check_tree_budget(len(mesh.faces), params)
    t_start = time.perf_counter()
    warnings = []
    origin, size = cubic_domain(mesh, params.padding)
    L = params.level_ceiling
    if ceiling is not None and ceiling.max_level != L:
        raise ParameterError(f"a level ceiling's deepest level ({ceiling.max_level}) must be the build's max level"
                             f" ({L}): the lattice is that deep")
    threshold = params.threshold(size)
    # Samples are float32: a threshold below their resolution cannot be met.
    resolution = float(np.spacing(np.float32(size)))
    if threshold < resolution:
        warnings.append(
            f"error threshold {threshold:.3g} is below the float32 resolution of the samples ({resolution:.3g}):"
            " every candidate cell is refined to max_level"
        )
    step = size / (1 << L)
    # Sheets get a thin closed shell in the field itself (core/sheets.py), so
    # every consumer of the samples sees it; `field` is `distance` when none.
    thickness = resolve_thickness(params.thickness, step)
    t_sheets = time.perf_counter()
    field, sheets = sheet_field(distance, thickness, step)  # memoised on `distance`: free when reused
    t_sheets = time.perf_counter() - t_sheets
    cache = SampleCache(field, origin, step, L, known=None if reuse is None else reuse.known)
    if tree_bytes + BYTES_PER_CELL + 8 * BYTES_PER_CACHED_SAMPLE > params.max_memory_bytes:
        raise BudgetError(f"memory budget of {params.max_memory_mb} MiB cannot hold even one cell")
    return _Setup(origin, size, L, threshold, thickness, field, sheets, cache, tree_bytes, warnings,
                  distance.init_seconds, t_start, t_sheets, dict(distance.seconds), ceiling, rim_reach(field))


@dataclass
class _Cells:
    """The cells of one level, in Morton order, with what travels with them from their parents.

    ``coords`` (n, 3) and ``morton`` (n,) int64; ``corner_values`` (n, 8) float64 and ``corner_margins``
    (n, 8) float32 (the parent's 27 grid); ``parent_err`` (n,) the parent's estimate; ``absmin`` (n,) the
    smallest |corner| (negative where the signs change); ``parent_same`` (n,) bool (rebuilds: the
    parent's 27 values are the previous build's).
    """

    coords: np.ndarray
    morton: np.ndarray
    corner_values: np.ndarray
    corner_margins: np.ndarray
    parent_err: np.ndarray
    absmin: np.ndarray
    parent_same: np.ndarray


@dataclass
class _Leaves:
    """The leaves emitted so far, level by level (lists of arrays, concatenated at assembly)."""

    levels: list = field(default_factory=list)
    coords: list = field(default_factory=list)
    starts: list = field(default_factory=list)  # first finest-level Morton code of each
    values: list = field(default_factory=list)  # (k, 8) corners: float32 as stored, float64 kept exact
    margins: list = field(default_factory=list)  # (k, 8) float32 sign margins, kept with exact samples
    count: int = 0

    def emit(self, level: int, L: int, cells: _Cells, leaf: np.ndarray, with_values: bool, exact: bool) -> None:
        self.levels.append(np.full(int(np.count_nonzero(leaf)), level, dtype=np.uint8))
        self.coords.append(cells.coords[leaf])
        self.starts.append(cells.morton[leaf] << (3 * (L - level)))
        if with_values:
            self.values.append(cells.corner_values[leaf] if exact else cells.corner_values[leaf].astype(np.float32))
            if exact:
                self.margins.append(cells.corner_margins[leaf])
        self.count += len(self.levels[-1])


@dataclass
class _Evaluated:
    """The evaluated cells of one level (``idx`` (m,) into the level): estimates, 27 grids, verdicts."""

    idx: np.ndarray
    err: np.ndarray
    values27: np.ndarray
    margins27: np.ndarray
    children_absmin: np.ndarray
    split: np.ndarray
    same: np.ndarray | None


@dataclass
class _Refined:
    """The refinement's outcome: the leaves, the last level's parents (their 27 grids are its samples) and facts."""

    leaves: _Leaves
    last_level: int
    last_parents: tuple | None  # (coords (g, 3), values27 (g, 27), margins27 (g, 27)) when the last level split
    max_leaf_estimate: float
    budget_limited: bool
    stopped_by_max_level: int


def _to_evaluate(kind: str, cells: _Cells, crossing: np.ndarray, capped: np.ndarray, params: BuildParams):
    """``(evaluate (n,) bool, stopped)``: which cells of a level query their test points.

    ``capped`` (n,) bool: the cells at their level ceiling (the max level, or the position's own), which
    cannot split. ``stopped``: of those in surface ADFs, the non-crossing leaves the seed's rule would
    still split (its relative bound does not hold there: reported, not hidden).
    """
    stopped = 0
    if kind == "surface" and capped.any():
        wanted = capped & ~crossing & (cells.parent_err >= params.surface_tolerance * cells.absmin)
        stopped = int(np.count_nonzero(wanted))
    if kind == "global":
        return ~capped, stopped
    if kind == "boundary":
        return crossing & ~capped, stopped
    # The seed's rule read literally: a non-crossing cell whose parent's estimate is already below
    # tolerance x its smallest |sample| stays a leaf without querying its own test points.
    settled = ~crossing & (cells.parent_err < params.surface_tolerance * cells.absmin)
    return ~settled & ~capped, stopped


def _within_budget(setup: _Setup, params: BuildParams, cells: _Cells, evaluate: np.ndarray, finished: int):
    """``(evaluate, limited)``: the worst case of this level is every evaluated cell splitting; when it does not
    fit, only the cells with the largest parent error are evaluated."""
    idx = np.flatnonzero(evaluate)
    n = len(cells.coords)
    per_cell = 19 * BYTES_PER_CACHED_SAMPLE + 7 * BYTES_PER_CELL
    used = setup.tree_bytes + BYTES_PER_CACHED_SAMPLE * len(setup.cache) + BYTES_PER_CELL * (finished + n)
    room = max(0, (params.max_memory_bytes - used) // per_cell)
    if len(idx) <= room:
        return evaluate, False
    priority = np.argsort(-cells.parent_err[idx], kind="stable")[: int(room)]
    keep = np.zeros(n, dtype=bool)
    keep[idx[priority]] = True
    return keep, True


def _evaluate(setup: _Setup, params: BuildParams, level: int, cells: _Cells, idx: np.ndarray,
              crossing: np.ndarray, half_diag: float, report, reuse, local_ceiling) -> _Evaluated:
    """Query the test points of the cells ``idx``, estimate their error and decide which split.

    ``local_ceiling`` (n,) int: each cell's level ceiling (the max level, or its position's own).
    """
    L, cache = setup.L, setup.cache
    eval_values = cells.corner_values[idx]
    eval_margins = cells.corner_margins[idx]
    test_values, test_margins = cache.test_points(
        level, cells.coords[idx], eval_values, eval_margins,
        progress=lambda done, total: report("build", (level + done / total) / (L + 1)),
    )
    err = np.abs(test_values - eval_values @ _PREDICT.T).max(axis=1)
    values27 = np.empty((len(idx), 27))
    values27[:, _CORNER27] = eval_values
    values27[:, _TEST27] = test_values
    margins27 = np.empty((len(idx), 27), dtype=np.float32)
    margins27[:, _CORNER27] = eval_margins
    margins27[:, _TEST27] = test_margins
    # The threshold is a promise: split with a calibrated margin below it (core/threshold.py).
    children_absmin = _children_absmin_or_negative(values27)  # (m, 8): the next level's, if split
    evaluated_coords = cells.coords[idx]

    def second_look(look):
        # The children's centres: 8 more exact values where 19 points leave the verdict in doubt.
        return cache.octant_errors(level, evaluated_coords[look], eval_values[look], eval_margins[look])

    # The second look is taken just above each cell's own ceiling (core/threshold.py).
    doubtful = level >= local_ceiling[idx] - threshold_rule.DENSE_LEVELS
    if params.kind != "global" and doubtful.any():
        # Only where the threshold test decides anything: a crossing cell or a crossing child.
        doubtful &= crossing[idx] | (children_absmin <= half_diag / 2.0).any(axis=1)
    threshold = setup.threshold
    if setup.ceiling is not None and threshold > 0:
        threshold = threshold * setup.ceiling.threshold_scale(local_ceiling[idx])  # coarser regions: larger
    exceeds = _exceeds(err, threshold, doubtful, second_look)
    same = None if reuse is None else reuse.same_values(level, evaluated_coords, values27)
    if params.kind == "global":
        split = exceeds
    else:
        split = _split_by_children(params.kind, children_absmin, err, exceeds, params.surface_tolerance,
                                   half_diag / 2.0, crossing[idx])
    if setup.rims is not None:
        # A cell holding a sheet's rim splits to its ceiling: the outline is a curve that 19 test points can
        # miss (a narrow arm, a notch), and only a rim leaf places its end (core/rims.py).
        span = setup.size / (1 << level)
        split |= setup.rims.near_boxes(setup.origin + evaluated_coords * span, np.full(len(idx), span),
                                       0.5 * setup.thickness)
    return _Evaluated(idx, err, values27, margins27, children_absmin, split, same)


def _children(cells: _Cells, split: np.ndarray, ev: _Evaluated, reuse) -> _Cells:
    """The next level: the children of split cells in corner order (so it stays Morton-ordered), their corners
    read from the parent's 27 grid."""
    chosen = ev.split
    parents = cells.coords[split]
    return _Cells(
        coords=(parents[:, None, :] * 2 + lattice.CORNER_OFFSETS[None]).reshape(-1, 3),
        morton=(cells.morton[split][:, None] * 8 + np.arange(8, dtype=np.int64)[None]).reshape(-1),
        corner_values=ev.values27[chosen][:, _CHILD_CORNER27].reshape(-1, 8),
        corner_margins=ev.margins27[chosen][:, _CHILD_CORNER27].reshape(-1, 8),
        parent_err=np.repeat(ev.err[chosen], 8),
        absmin=ev.children_absmin[chosen].reshape(-1),
        parent_same=np.repeat(ev.same[chosen], 8) if reuse is not None else np.zeros(8 * len(parents), bool),
    )


def _refine(setup: _Setup, params: BuildParams, report, reuse, exact: bool, on_snapshot, snapshots) -> _Refined:
    """Breadth-first refinement from the root to the leaves (the module docstring's steps 1-3)."""
    L, size, cache = setup.L, setup.size, setup.cache
    root = np.zeros((1, 3), dtype=np.int64)
    values, margins = cache.corners(lattice.corner_lattice(np.zeros(1, np.int64), root, L))
    cells = _Cells(root, np.zeros(1, dtype=np.int64), values, margins, np.full(1, np.inf),
                   _absmin_or_negative(values), np.zeros(1, dtype=bool))
    leaves = _Leaves()
    max_leaf_estimate, budget_limited, stopped, last_parents = 0.0, False, 0, None
    for level in range(L + 1):
        n = len(cells.coords)
        report("build", level / (L + 1))
        if on_snapshot is not None and level in snapshots and level < L:
            on_snapshot(level, _snapshot(setup, params, leaves, level, cells))
        half_diag = np.sqrt(3.0) / 2.0 * size / (1 << level)
        crossing = cells.absmin <= half_diag
        local = np.full(n, L) if setup.ceiling is None else setup.ceiling.at(level, cells.coords)
        evaluate, stopped_here = _to_evaluate(params.kind, cells, crossing, level >= local, params)
        stopped = stopped_here or stopped
        reused = None
        if reuse is not None:
            # Cells whose whole box kept its field: the previous build's subtree, copied at the end.
            reused = reuse.take(level, cells.coords, cells.morton, cells.corner_values, evaluate, crossing,
                                cells.parent_same)
            evaluate &= ~reused
        else:
            evaluate, limited = _within_budget(setup, params, cells, evaluate, leaves.count)
            budget_limited |= limited
        idx = np.flatnonzero(evaluate)
        split = np.zeros(n, dtype=bool)
        ev = None
        if len(idx):
            ev = _evaluate(setup, params, level, cells, idx, crossing, half_diag, report, reuse, local)
            split[idx] = ev.split
            if (~ev.split).any():
                max_leaf_estimate = max(max_leaf_estimate, float(ev.err[~ev.split].max()))
        leaf = ~split if reused is None else ~split & ~reused
        last = not split.any()  # no cell of this level has children here
        # The last level's samples are its parents' 27 grids (assembly), unless a rebuild merges leaves.
        leaves.emit(level, L, cells, leaf, with_values=not (last and level) or reuse is not None, exact=exact)
        if last:
            break
        last_parents = (cells.coords[split], ev.values27[ev.split], ev.margins27[ev.split])
        cells = _children(cells, split, ev, reuse)
    return _Refined(leaves, level, last_parents, max_leaf_estimate, budget_limited, stopped)


def _assemble(setup: _Setup, refined: _Refined, reuse, exact: bool):
    """``(levels, coords, keys, corner, values, margins)``: the leaves in depth-first order and one sample per
    distinct corner (float64 values and their margins when kept exact, else float32 and None)."""
    L, leaves, level = setup.L, refined.leaves, refined.last_level
    levels = np.concatenate(leaves.levels)
    cell_coords = np.concatenate(leaves.coords)
    margins = None
    if reuse is not None:
        # New leaves and the previous build's reused subtrees, in Morton order, one sample per point.
        return reuse.merge(levels, cell_coords, np.concatenate(leaves.values), np.concatenate(leaves.margins),
                           np.concatenate(leaves.starts))
    if level:
        # The last level's cells are all leaves, 8 siblings per parent: their 64 corners are the
        # parent's 27 grid points, so those enter the deduplication 27 (not 64) per parent.
        pcoords, parents27, margins27 = refined.last_parents
        keys, corner_index, first = _distinct_samples(
            levels[: -len(leaves.levels[-1])], cell_coords[: -len(leaves.levels[-1])], pcoords, level, L)
        head = np.concatenate(leaves.values).reshape(-1)
        values = np.concatenate([head, parents27.astype(head.dtype).reshape(-1)])[first]
        if exact:
            margins = np.concatenate([np.concatenate(leaves.margins).reshape(-1), margins27.reshape(-1)])[first]
    else:
        keys, corner_index, first = lattice.distinct_corners(levels, cell_coords, L, return_first=True)
        values = leaves.values[0].reshape(-1)[first]
        if exact:
            margins = leaves.margins[0].reshape(-1)[first]
    # Leaves are disjoint: their start codes are distinct and each level's run is already sorted.
    order = lattice.argsort_distinct(np.concatenate(leaves.starts), 3 * L)
    return levels[order], cell_coords[order], keys, corner_index[order], values, margins


def _info(mesh: Mesh, params: BuildParams, setup: _Setup, refined: _Refined, levels: np.ndarray,
          distance: SignedDistance, reuse, t_build: float) -> dict:
    """The build's facts (``adf.info``): threshold, queries, estimates, timings, the mesh."""
    cache, sheets = setup.cache, setup.sheets
    return {
        "threshold": setup.threshold,
        "level_reached": int(levels.max()),
        "budget_limited": refined.budget_limited,
        "warnings": setup.warnings,
        "max_leaf_error_estimate": refined.max_leaf_estimate,
        "exact_queries": len(cache),
        "plan": None,
        "surface_stopped_by_max_level": refined.stopped_by_max_level if params.kind == "surface" else None,
        "sheets": sheets.summary(mesh, setup.thickness) if sheets is not None else None,
        "seconds": {
            "distance_tree": setup.t_tree,
            "distance_queries": cache.seconds,
            "distance_unsigned": distance.seconds["unsigned"] - setup.oracle_seconds["unsigned"],
            "distance_winding": distance.seconds["winding"] - setup.oracle_seconds["winding"],
            "sign_inheritance": cache.inherit_seconds,
            "sheets": setup.t_sheets,
            "subdivision": t_build - cache.seconds - cache.inherit_seconds - setup.t_sheets,
        },
        "sign_inherited": cache.inherited,
        "rebuild": reuse.summary() if reuse is not None else None,
        "level_ceiling": setup.ceiling.summary() if setup.ceiling is not None else None,
        "mesh": {
            "vertices": int(len(mesh.vertices)),
            "faces": int(len(mesh.faces)),
            "area": mesh.area,
            "hash": mesh.content_hash,
            "repairs": mesh.repairs,
        },
    }


def build(
    mesh: Mesh,
    params: BuildParams | None = None,
    progress: ProgressFn | None = None,
    distance: SignedDistance | None = None,
    reuse=None,
    keep_source: bool = False,
    on_snapshot: Callable[[int, ADF], None] | None = None,
    snapshots: tuple = (),
    ceiling: LevelCeiling | None = None,
) -> ADF:
    """Build an ADF of ``mesh``: :func:`_setup`, :func:`_refine`, :func:`_assemble`, then the sheet leaves and the
    threshold report.

    Args:
        mesh: a validated :class:`Mesh`.
        params: what to build (defaults: surface ADF, level 8), with an
            explicit threshold: a ``target_error`` is turned into settings
            by the planning layer above (:func:`adf_addon.planning.planned_build`),
            whose probe builds call this function.
        progress: ``progress(phase, fraction)``; may raise to cancel — the
            exception propagates and nothing is left half-built.
        distance: a prebuilt oracle for ``mesh`` (reused across builds).
        reuse: an incremental rebuild's record of the previous ADF (:class:`.rebuild.SubtreeReuse`): each
            level, ``reuse.take(level, coords, morton, corner_values, evaluate, crossing, parent_same)``
            names the cells whose subtree is the previous build's (they are neither evaluated nor emitted
            here), and ``reuse.merge(...)`` joins those subtrees' leaves to the new ones. The budget is the
            caller's to check then (a budget-limited build depends on every cell's queries).
        keep_source: keep the mesh and the float64 samples in ``adf.source`` (:mod:`.source`), so the
            ADF can seed an incremental rebuild (:func:`.rebuild.rebuild`); rebuilds always keep them.
        on_snapshot, snapshots: for each level of ``snapshots`` (below the max level), when the build
            reaches it, ``on_snapshot(level, preview)`` with the octree so far, that level's cells as its
            leaves (:func:`_snapshot`): a progressive build's preview at no extra query. It may raise (a
            :class:`StopRefining`-like exception stops the build there).
        ceiling: a :class:`.ceiling.LevelCeiling` whose deepest level is ``params.max_level``: each cell
            splits only below the ceiling at its position (Build ADFs for View's refinement near the
            camera); kept on the ADF (``adf.ceiling``). None: ``max_level`` everywhere.

    Raises:
        BudgetError: when the budget cannot hold even the root cell.
        ParameterError: when ``params`` has a ``target_error`` (plan it first), or a ceiling's deepest level
            is not the max level.
    """
    params = params or BuildParams()
    if params.target_error is not None:
        raise ParameterError(
            "build() takes explicit settings: turn target_error into a max level and threshold with"
            " adf_addon.planning.planned_build (or planning.target.plan) first"
        )
    check_tree_budget(len(mesh.faces), params)  # before the trees, so a refused mesh costs nothing
    if distance is None:
        distance = SignedDistance(mesh)
    setup = _setup(mesh, params, distance, reuse, ceiling)

    def report(phase: str, fraction: float) -> None:
        if progress is not None:
            progress(phase, min(max(fraction, 0.0), 1.0))

    exact = keep_source or reuse is not None
    refined = _refine(setup, params, report, reuse, exact, on_snapshot, snapshots)
    t_build = time.perf_counter() - setup.t_start
    report("assemble", 0.0)
    t0 = time.perf_counter()
    levels, cell_coords, keys, corner_index, values, margins = _assemble(setup, refined, reuse, exact)
    info = _info(mesh, params, setup, refined, levels, distance, reuse, t_build)
    adf = ADF(setup.origin, setup.size, setup.L, params.kind, levels, values.astype(np.float32), params.to_dict(),
              info, derived=(cell_coords, keys, corner_index))
    adf.ceiling = ceiling
    if values.dtype == np.float64 and not params.crack_free:
        from .source import BuildSource

        adf.source = BuildSource(mesh, values, margins)
    if params.crack_free:
        report("crack-free", 0.0)
        adf = constrain_t_junctions(adf)  # same octree, C0 field; records info["crack_free"]
        info = adf.info
    t_sides = time.perf_counter()
    attach_side_masks(adf, setup.field)  # sheet leaves: the shell holds between lattice planes (core/sheets.py)
    if adf.sheet_count or adf.rim_count:
        adf.info["sheets"]["sheet_leaves"] = adf.sheet_count
        adf.info["sheets"]["rim_leaves"] = adf.rim_count
    t_sides = time.perf_counter() - t_sides
    info["seconds"]["sheets"] += t_sides
    info["seconds"]["assemble"] = time.perf_counter() - t0 - t_sides  # the side masks count as sheets, once
    t0 = time.perf_counter()
    _check_max_level(adf, setup.threshold, params.kind, adf.info.setdefault("warnings", []), setup.field)
    info["seconds"]["threshold_check"] = time.perf_counter() - t0
    info["seconds"]["total"] = time.perf_counter() - setup.t_start + setup.t_tree
    report("assemble", 1.0)
    return adf
