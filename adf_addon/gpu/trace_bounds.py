"""Where a traced iso-surface can be: boxes of the field's sublevel sets, so rays start at the surface's box.

The tracer's rays enter the ADF's cube, which is the mesh's largest extent
padded by 5% on every side and is a cube even for a long, flat mesh. Every
leaf between the cube's face and the surface costs a ray one query, although
the field there is far above the iso-value. Inside a leaf the field is the
trilinear blend of its corners, so the set where it is at or below a
threshold t, {x : f(x) <= t}, can be bounded exactly from the corners. Along
one axis, the minimum of the trilinear over a cross-section is at one of the
section's four corners, each a linear blend along one of the leaf's four edges
on that axis. So the leaf's part of the set spans, along that axis, the union
of the four edges' intervals where their blend is <= t. The union over leaves
is the box a ray needs to search; outside it the field exceeds t everywhere.

A pack stores that box for a ladder of thresholds (:data:`THRESHOLD_CELLS`,
in finest cells), because the iso-value is a draw-time setting. The host takes
the smallest row at or above ``iso + eps + slack`` (:func:`box_for`): a row for a
higher threshold holds a larger box, so the choice is conservative. Above the
last row it takes the whole cube. ``slack`` covers what the GPU reads beyond the
float32 samples, namely the ``brick`` layout's 16-bit quantisation.

Sheet leaves (``core/sheets.py``) dip between their corners. The whole leaf
is in every row's box.
"""

from __future__ import annotations

import numpy as np

#: Thresholds of the stored rows, in finest cells. The default hit threshold (iso 0, eps 0.05 cell)
#: takes the 0.0625 row; offset surfaces take the row above their iso.
THRESHOLD_CELLS = (-16.0, -4.0, -1.0, 0.0, 0.0625, 0.25, 1.0, 4.0, 16.0, 64.0)
#: The unit cube: the box when nothing narrower is known.
FULL_BOX = (np.zeros(3), np.ones(3))
#: Corner k of a cell is at (k & 1, k >> 1 & 1, k >> 2 & 1); each axis's four edges, as (start, end) corners.
_EDGES = tuple(
    tuple((k, k | (1 << axis)) for k in range(8) if not k & (1 << axis)) for axis in range(3)
)


def _axis_extent(values: np.ndarray, t: float, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` (n,) float64 in [0, 1] cell units: where along ``axis`` cells with corners (n, 8) reach <= t.

    Empty where no edge reaches t (lo > hi then).
    """
    lo = np.full(len(values), np.inf)
    hi = np.full(len(values), -np.inf)
    for a_k, b_k in _EDGES[axis]:
        a, b = values[:, a_k], values[:, b_k]
        with np.errstate(divide="ignore", invalid="ignore"):
            cross = np.clip((t - a) / (b - a), 0.0, 1.0)
        start = np.where(a <= t, 0.0, np.where(b <= t, cross, np.inf))
        end = np.where(b <= t, 1.0, np.where(a <= t, cross, -np.inf))
        np.minimum(lo, start, out=lo)
        np.maximum(hi, end, out=hi)
    return lo, hi


def sublevel_box(cell_lo: np.ndarray, span: np.ndarray, values: np.ndarray, t: float,
                 always: np.ndarray | None = None, extremes=None,
                 columns=None) -> tuple[np.ndarray, np.ndarray] | None:
    """The box of {x : trilinear field <= t} over cells, or None when it is empty.

    Args:
        cell_lo: (n, 3) float64, each cell's low corner (any unit).
        span: (n,) float64, each cell's edge length (same unit).
        values: (n, 8) corner values (corner k at (k & 1, k >> 1 & 1, k >> 2 & 1)).
        t: the threshold, in the values' unit.
        always: (n,) bool, cells whose whole box counts whatever their corners (sheet leaves).
        extremes: ``(min, max)`` (n,) of ``values`` over the corners, when the caller has them.
        columns: per axis ``(low faces, high faces)`` (n,) contiguous, when the caller has them.

    Only the cells that can set a face of the box are solved exactly: along each axis and direction,
    a cell the threshold cuts reaches at most to its far face, so cells starting beyond the nearest
    such face (or beyond a cell wholly below t) cannot be the extreme one.
    """
    vmin, vmax = extremes if extremes is not None else (values.min(axis=1), values.max(axis=1))
    vmin, vmax = vmin.astype(np.float64), vmax.astype(np.float64)
    low, whole = vmin <= t, vmax <= t
    if always is not None:
        whole = whole | always
        low = low | always
    if not low.any():
        return None
    part = low & ~whole
    lo, hi = np.empty(3), np.empty(3)
    for axis in range(3):
        first, last = columns[axis] if columns is not None else (cell_lo[:, axis], cell_lo[:, axis] + span)
        # Low face: an achieved value (a whole cell's face, or a cut cell's far face as a bound on its start).
        bound = min(first.min(where=whole, initial=np.inf), last.min(where=part, initial=np.inf))
        cand = np.flatnonzero(part & (first < bound))
        if len(cand):
            a, _ = _axis_extent(values[cand].astype(np.float64), t, axis)
            bound = min(bound, float((first[cand] + a * span[cand]).min()))
        lo[axis] = bound
        bound = max(last.max(where=whole, initial=-np.inf), first.max(where=part, initial=-np.inf))
        cand = np.flatnonzero(part & (last > bound))
        if len(cand):
            _, b = _axis_extent(values[cand].astype(np.float64), t, axis)
            bound = max(bound, float((first[cand] + b * span[cand]).max()))
        hi[axis] = bound
    return lo, hi


def table(cell_lo: np.ndarray, span: np.ndarray, values: np.ndarray, finest: float, size: float,
          always: np.ndarray | None = None, slack: float = 0.0) -> list[list[float]]:
    """The stored ladder: rows ``[t, lo_x, lo_y, lo_z, hi_x, hi_y, hi_z]`` (t mesh units, box in u space).

    ``cell_lo`` and ``span`` in mesh units relative to the cube's origin, ``finest`` the finest cell and
    ``size`` the cube's edge, both in mesh units. An empty sublevel set stores an empty box (lo > hi).
    Row t holds the set where the values less ``slack`` are <= t: a layout whose values the GPU reads up
    to ``slack`` lower (quantisation) stays inside its row's box.
    """
    rows = []
    # Over the 8 columns, not along the short rows (3x faster), and the faces per axis: once for all rows.
    corners = [values[:, k] for k in range(8)]
    extremes = (np.minimum.reduce(corners), np.maximum.reduce(corners))
    columns = [(np.ascontiguousarray(cell_lo[:, a]), cell_lo[:, a] + span) for a in range(3)]
    for s in THRESHOLD_CELLS:
        t = s * finest
        box = sublevel_box(cell_lo, span, values, t + slack, always, extremes, columns)
        if box is None:
            lo, hi = np.full(3, 1.0), np.zeros(3)
        else:
            lo, hi = np.clip(box[0] / size, 0.0, 1.0), np.clip(box[1] / size, 0.0, 1.0)
        rows.append([float(t), *map(float, lo), *map(float, hi)])
    return rows


def adf_table(adf, slack: float = 0.0) -> list[list[float]]:
    """:func:`table` of an ADF's leaves; ``slack`` (mesh units): how far below the float32 samples the
    values a layout reads may lie (the ``brick`` layout's quantisation)."""
    span = adf.finest_cell * np.left_shift(1, adf.max_level - adf.leaf_level.astype(np.int64)).astype(np.float64)
    cell_lo = adf.leaf_coord.astype(np.float64) * span[:, None]  # coordinates at each leaf's own level
    always = None
    if getattr(adf, "sheet_count", 0) or getattr(adf, "rim_count", 0):
        always = np.zeros(adf.leaf_count, dtype=bool)
        always[adf.sheet_leaf.astype(np.int64)] = True
        always[adf.rim_leaf.astype(np.int64)] = True
    return table(cell_lo, span, adf.leaf_corner_values(), adf.finest_cell, adf.size, always, slack)


def read_slack(adf, quantised: bool) -> float:
    """How far below the float32 samples the field a GPU layout reads may lie, mesh units.

    float32 rounding of the trilinear blend (a few ulps of the largest |sample|), plus half a 16-bit step
    of the largest spread a quantised layout stores (each brick's and coarse leaf's range is at most
    the spread of all samples).
    """
    values = adf.sample_value
    if not len(values):
        return 0.0
    top = float(np.abs(values).max())
    slack = 8.0 * float(np.spacing(np.float32(top)))
    if quantised:
        slack += (float(values.max()) - float(values.min())) / 65535.0
    return slack


def box_for(rows, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """``(lo (3,), hi (3,))`` u space: the box of the smallest stored row at or above ``threshold``.

    The unit cube when no row is (``rows`` None: a pack stored before the boxes, or a peer without them).
    An empty row gives an empty box (lo > hi): every ray misses.
    """
    if rows:
        for row in rows:
            if row[0] >= threshold:
                return np.asarray(row[1:4], dtype=np.float64), np.asarray(row[4:7], dtype=np.float64)
    return FULL_BOX
