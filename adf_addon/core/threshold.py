"""The error threshold as a promise: a calibrated split test, and the leaves the max level left unmet.

The builder estimates a cell's error at its 19 test points (centre, face
centres, edge midpoints). That is exact up to cubic terms for a smooth field,
but the distance field has kinks (its medial axis: a sphere's centre, a torus's
core circle, creases of a scan) and a kink between test points hides error:
at 20,000 fresh points on a sphere and a torus at levels 5-7 a leaf's true max
error reached 2.45x its estimate. So a cell splits when its estimate exceeds
:data:`MARGIN` (``tol.error_test_margin``) times the threshold; the margin is
calibrated by ``python -m benchmarks.threshold`` (docs/benchmarks/tradeoff.md,
"The threshold as a promise").

That margin splits many cells whose error is in fact below the threshold, and one
level above the max level each split is 8 leaves. There a cell whose estimate lies
between :data:`MARGIN` and 1 times the threshold gets a *second look*: its error at
its 8 octant centres (the children's centres, between the 19 points; their signs are
inherited like the test points'), and it splits only when the larger of the two
estimates exceeds :data:`DENSE_MARGIN` times the threshold (0.7, calibrated by the same
benchmark; ``tol.error_dense_margin`` says what was measured).

No margin helps the cells the max level stops: near a kink the interpolation
error only halves per level, so a threshold can be out of reach at the chosen
level. :func:`unmet_leaves` finds those leaves *from the ADF alone*: a
max-level leaf's parent split, and the parent's 19 test points are exactly the
corners of its 8 children, all stored samples; so the parent's estimate is
recomputed without any exact query (and the grandparent's, for the rate at
which the error decays there), and a leaf is unmet when its predicted error
exceeds :data:`MAX_LEVEL_MARGIN` of the threshold (a prediction is less sure
than an estimate: 1/8, calibrated by ``benchmarks.threshold``, see ``tol``). The build
records them (``info["threshold_unmet"]``) and warns; the promise is the
threshold everywhere else (global ADFs) or within two finest cells of the
surface (boundary and surface ADFs: their crossing leaves). With a level ceiling
that varies across the cube (:mod:`.ceiling`) "the max level" is each region's own:
the leaves checked are those at their ceiling (:func:`capped_leaves`).
"""

from __future__ import annotations

import numpy as np

from . import lattice
from .crossing import leaf_crossing
from .tolerance import tol

#: Fraction of the threshold above which a cell's 19-point estimate splits it.
MARGIN = tol.error_test_margin
#: Fraction of the threshold above which a max-level leaf's *predicted* error reports it unmet.
MAX_LEVEL_MARGIN = tol.max_level_test_margin
#: Error decay per level assumed where no grandparent tells (a kink: linear in the cell size).
KINK_DECAY = 0.5
#: A cell one level above the max whose 19-point estimate lies between MARGIN x E and E gets a second look
#: at its 8 octant centres and splits only when the larger estimate exceeds this fraction of E (None: none).
DENSE_MARGIN = tol.error_dense_margin
#: The second look is taken in the cells of this many levels above the max level.
DENSE_LEVELS = 1
#: Boundary and surface ADFs: a crossing cell above the split test splits even when no child crosses.
PROMISE_NEAR_SURFACE = True

#: (27, 3) the 3x3x3 half-cell grid, index a + 3b + 9c; corners where no coordinate is 1.
_GRID27 = lattice.GRID27
_IS_CORNER = np.all(_GRID27 != 1, axis=1)
#: (19, 8) trilinear weights of a cell's corners (in grid order) at its 19 test points.
_TEST_WEIGHTS = np.prod(np.where((_GRID27[_IS_CORNER] // 2)[None, :, :] == 1, (_GRID27[~_IS_CORNER] / 2.0)[:, None, :],
                                 1.0 - (_GRID27[~_IS_CORNER] / 2.0)[:, None, :]), axis=2)


def split_threshold(threshold: float) -> float:
    """The estimate above which a cell splits: :data:`MARGIN` x ``threshold``."""
    return MARGIN * threshold


def capped_leaves(adf) -> np.ndarray:
    """(N,) bool: leaves at their level ceiling — ``max_level``, or where an ADF built with a
    :class:`.ceiling.LevelCeiling` stops (the leaves a finer level could have split)."""
    ceiling = getattr(adf, "ceiling", None)
    if ceiling is None:
        return adf.leaf_level == adf.max_level
    return ceiling.capped(adf.leaf_level, adf.leaf_coord)


def ancestor_estimates(adf, candidates: np.ndarray, generations: int = 1) -> np.ndarray:
    """(N,) float64: the 19-point error estimate of each capped candidate leaf's ancestor.

    ``generations`` 1 is the parent, 2 the grandparent. Read from the ADF's own
    samples (see the module docstring): an ancestor's 27 half-cell points are
    corners of its children, which are leaves or split cells, so they are all
    samples. 0 where a point is missing (cannot happen in a plain build), for
    leaves above ``generations`` and outside the candidates.
    """
    out = np.zeros(len(adf.leaf_level))
    L = adf.max_level
    capped = candidates & capped_leaves(adf)
    for level in np.unique(adf.leaf_level[capped]):
        level = int(level)
        if level < generations:
            continue
        idx = np.flatnonzero(capped & (adf.leaf_level == level))
        span = 1 << (L - level + generations - 1)  # the ancestor's half cell in finest cells
        # A leaf's own Morton code is its start shifted to its level, so its ancestor's is a further shift;
        # the leaves are in Morton order, so equal ancestors are adjacent (no sort).
        code = adf.leaf_start[idx] >> (3 * (L - level + generations))
        new = np.empty(len(code), dtype=bool)
        new[0] = True
        np.not_equal(code[1:], code[:-1], out=new[1:])
        inverse = np.cumsum(new) - 1
        anc = lattice.morton_decode(code[new])
        keys = lattice.sample_keys(anc * (2 * span), L)[:, None] + span * lattice.sample_keys(_GRID27, L)[None, :]
        pos = np.minimum(np.searchsorted(adf.sample_key, keys), len(adf.sample_key) - 1)
        present = (adf.sample_key[pos] == keys).all(axis=1)
        values = adf.sample_value.astype(np.float64)[pos]
        err = np.abs(values[:, ~_IS_CORNER] - values[:, _IS_CORNER] @ _TEST_WEIGHTS.T).max(axis=1)
        out[idx] = np.where(present, err, 0.0)[inverse.ravel()]
    return out


def predicted_errors(adf, candidates: np.ndarray) -> np.ndarray:
    """(N,) float64: predicted error of each max-level candidate leaf (0 elsewhere).

    The parent's estimate times the decay from the grandparent to the parent,
    clamped to [1/4 (smooth: quadratic convergence), 1 (no convergence)]: a
    kink decays 2x per level, a smooth region 4x.
    """
    parent = ancestor_estimates(adf, candidates, 1)
    grand = ancestor_estimates(adf, candidates, 2)
    decay = np.where(grand > 0, parent / np.maximum(grand, 1e-300), KINK_DECAY)
    return parent * np.clip(decay, 0.25, 1.0)


def leaf_thresholds(adf, threshold: float):
    """The threshold each leaf was built to: ``threshold`` itself, or per leaf (N,) where a level ceiling scales
    it by region (:meth:`.ceiling.LevelCeiling.threshold_scale`)."""
    ceiling = getattr(adf, "ceiling", None)
    if ceiling is None or threshold <= 0:
        return threshold
    return threshold * ceiling.threshold_scale(ceiling.at_leaves(adf.leaf_level, adf.leaf_coord))


def unmet_leaves(adf, threshold: float, candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(unmet (N,) bool, predicted (N,) float64)``: capped leaves predicted to miss their threshold."""
    predicted = predicted_errors(adf, candidates)
    if threshold <= 0:
        return np.zeros(len(predicted), dtype=bool), predicted
    return predicted > MAX_LEVEL_MARGIN * leaf_thresholds(adf, threshold), predicted


def promised_leaves(adf) -> np.ndarray:
    """(N,) bool: leaves where the threshold is promised (global: all; others: crossing), unmet ones excluded."""

    threshold = float((adf.info or {}).get("threshold") or 0.0)
    candidates = np.ones(len(adf.leaf_level), dtype=bool) if adf.kind == "global" else leaf_crossing(adf)
    unmet, _ = unmet_leaves(adf, threshold, candidates)
    return candidates & ~unmet


def report(adf, threshold: float, kind: str, near_sheet=None) -> dict:
    """JSON-able ``info["threshold_unmet"]``: the max-level leaves where E is not promised.

    ``leaves``, ``volume_fraction`` and ``bounds`` of those predicted above
    :data:`MAX_LEVEL_MARGIN` x E (not promised), ``likely_missed_leaves`` of
    those predicted above E itself (the build warns about these),
    ``max_predicted_error`` over all checked ones. ``near_sheet(points (k, 3))
    -> (k,) bool`` marks leaves at a sheet's shell, whose fold on the sheet
    (``|d| - t/2`` is V-shaped there) is expected to be above a tight
    threshold: those are counted as ``likely_missed_at_sheets`` instead.
    """

    candidates = capped_leaves(adf)
    if kind != "global":
        candidates &= leaf_crossing(adf)
    unmet, predicted = unmet_leaves(adf, threshold, candidates)
    idx = np.flatnonzero(unmet)
    out = {"checked_leaves": int(candidates.sum()), "leaves": int(len(idx)), "volume_fraction": 0.0,
           "max_predicted_error": float(predicted.max()) if len(predicted) else 0.0, "bounds": None,
           "likely_missed_leaves": 0, "likely_missed_at_sheets": 0}
    likely = np.flatnonzero(predicted > leaf_thresholds(adf, threshold)) if threshold > 0 else \
        np.empty(0, dtype=np.int64)
    if len(likely) and near_sheet is not None:
        centre = adf.origin + (adf.leaf_coord[likely] + 0.5) * adf.finest_cell
        at_sheet = near_sheet(centre)
        out["likely_missed_at_sheets"] = int(np.count_nonzero(at_sheet))
        likely = likely[~at_sheet]
    out["likely_missed_leaves"] = int(len(likely))
    if len(idx):
        cell = adf.finest_cell
        out["volume_fraction"] = float(len(idx) * (cell / adf.size) ** 3)
        lo = adf.origin + adf.leaf_coord[idx] * cell
        out["bounds"] = [lo.min(axis=0).tolist(), (lo.max(axis=0) + cell).tolist()]
    return out
