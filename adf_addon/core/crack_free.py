"""C0 continuity across leaves of different levels: measure the jumps, and remove them.

Where a coarse leaf meets finer leaves, the finer leaves have corners on the
coarse leaf's face or edge that the coarse leaf does not have (*T-junctions*).
Their samples are exact distances, while the coarse leaf interpolates its own
corners there, so the reconstruction jumps across the face (the seed's C0
discontinuity, section 4.4: small cracks in the surface under zoom).

* :func:`face_jumps` measures the jump on every fine-leaf face that borders a
  coarser leaf, evaluating each side's own trilinear interpolant at the same
  points of the face.
* :func:`constrain_t_junctions` replaces every T-junction sample by the
  coarse leaf's interpolant at it, which makes the field continuous. It is the
  distance-field counterpart of the normal texture's re-estimation
  (``adf_addon/gpu/normals.py``, seed section 4.4.2), written again here
  because the core does not import the GPU package.

Pure numpy: no mesh, no distance queries, no GL.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import lattice
from .adf import ADF
from .sampling import trilinear_weights

#: (6, 2) axis and side (0: low face, 1: high face) of the six faces of a cell.
FACES = np.array([[axis, side] for axis in range(3) for side in (0, 1)], dtype=np.int64)


def _span(adf: ADF) -> np.ndarray:
    """(N,) int64 edge of every leaf in finest cells."""
    return np.left_shift(np.int64(1), adf.max_level - adf.leaf_level.astype(np.int64))


def _leaf_of_cells(adf: ADF, level: int, coord: np.ndarray) -> np.ndarray:
    """(K,) int64 index of the leaf equal to each level-``level`` cell (K, 3), or -1 where that cell is no leaf."""
    start = lattice.morton_encode(coord << (adf.max_level - level))
    leaf = np.searchsorted(adf.leaf_start, start, side="right") - 1
    return np.where(adf.leaf_level[leaf] == level, leaf, -1)


def _leaf_at_lattice(adf: ADF, q: np.ndarray) -> np.ndarray:
    """(K,) int64 leaf containing each (K, 3) finest-cell coordinate (all inside the cube)."""
    return np.searchsorted(adf.leaf_start, lattice.morton_encode(q), side="right") - 1


def leaf_values_at(adf: ADF, leaf: np.ndarray, p: np.ndarray, values: np.ndarray | None = None) -> np.ndarray:
    """(K,) float64 trilinear interpolant of ``leaf`` (K,) at (K, 3) lattice-space points ``p``.

    Lattice space: a finest cell is 1 unit, so a leaf of level l spans
    ``2^(L-l)`` units. The point need not lie inside the leaf (the interpolant
    is extended), which is what evaluating "the other side" of a face needs.

    Args:
        values: (S,) sample values to use instead of ``adf.sample_value``.
    """
    values = adf.sample_value if values is None else values
    span = _span(adf)[leaf].astype(np.float64)
    t = (np.asarray(p, dtype=np.float64) - adf.leaf_coord[leaf] * span[:, None]) / span[:, None]
    corners = values[adf.leaf_corner[leaf]].astype(np.float64)
    return np.einsum("kc,kc->k", trilinear_weights(t), corners)


def t_junction_hosts(adf: ADF):
    """Yield ``(level, samples, host_leaf)`` for every level, coarse to fine.

    ``samples`` (K,) are the samples lying on a face or an edge of a leaf of
    that level without being one of its corners (so they are corners of finer
    leaves only), ``host_leaf`` (K,) one such leaf. Levels come in increasing
    order so a caller that rewrites the samples sees every host's corners final
    (a corner of a level-l leaf can only be a T-junction of a coarser leaf).
    """
    p = adf.sample_lattice
    span_leaf = _span(adf)
    finest = np.full(adf.sample_count, 1 << adf.max_level, dtype=np.int64)
    np.minimum.at(finest, adf.leaf_corner.ravel(), np.repeat(span_leaf, 8))
    for level in range(adf.max_level):
        s = 1 << (adf.max_level - level)
        aligned = p % s == 0
        # On a level-l cell's boundary but not its corner, and a corner of finer leaves only.
        cand = np.flatnonzero(aligned.any(axis=1) & ~aligned.all(axis=1) & (finest < s))
        if not len(cand):
            continue
        found = np.full(len(cand), -1, dtype=np.int64)
        limit = (1 << level) - 1
        for combo in lattice.CORNER_OFFSETS:
            # The up to 8 cells sharing the point: one step back on each aligned axis.
            c = p[cand] // s - combo[None, :] * aligned[cand]
            ok = np.all((c >= 0) & (c <= limit), axis=1) & (found < 0)
            leaf = np.full(len(cand), -1, dtype=np.int64)
            leaf[ok] = _leaf_of_cells(adf, level, c[ok])
            found = np.where(leaf >= 0, leaf, found)
        hit = found >= 0
        if hit.any():
            yield level, cand[hit], found[hit]


def constrain_t_junctions(adf: ADF) -> ADF:
    """A copy of ``adf`` whose reconstruction is continuous (C0) across every coarse/fine face and edge.

    Every T-junction sample (a corner of finer leaves lying on a face or edge
    of a coarser leaf) is replaced by the coarser leaf's trilinear value at
    it, which on a face is the bilinear and on an edge the linear interpolant
    of that leaf's corners. The finer leaf's restriction to the shared face is
    the bilinear interpolant of its four face corners, which now all lie on
    the coarse leaf's bilinear function, so both sides agree on the whole
    face (a bilinear function is determined by four corners). Hosts are
    processed coarse to fine, so a host's corners are final when it is used;
    a sample on the faces of several hosts gets the same value from each
    (shared edges interpolate shared corners).

    What it costs: no bytes (the same octree and the same number of samples),
    and some accuracy next to coarse leaves: the finer leaves there inherit
    the coarse leaf's error along the shared face (measure it with
    ``core.stats.measure_error``). Coarse-leaf corners and samples that are
    no T-junction are unchanged.

    Returns:
        a new :class:`ADF` (same octree, same kind); ``info['crack_free']``
        records how many samples are T-junctions and how much they moved (mesh units).
    """
    values = adf.sample_value.astype(np.float64)
    rewritten = np.zeros(adf.sample_count, dtype=bool)
    for _level, samples, host in t_junction_hosts(adf):
        # Computed before assigning: a host's corners are never T-junctions of its own level.
        new = leaf_values_at(adf, host, adf.sample_lattice[samples], values)
        values[samples] = new
        rewritten[samples] = True
    delta = np.abs(values - adf.sample_value.astype(np.float64))
    info = {**adf.info, "crack_free": {
        "t_junctions": int(rewritten.sum()),
        "max_change": float(delta.max()) if len(delta) else 0.0,
        "mean_change": float(delta[delta > 0].mean()) if np.any(delta > 0) else 0.0,
        "finest_cell": adf.finest_cell,
    }}
    return ADF(
        origin=adf.origin, size=adf.size, max_level=adf.max_level, kind=adf.kind,
        leaf_level=adf.leaf_level, sample_value=values.astype(np.float32),
        params=dict(adf.params), info=info,
        derived=(adf.leaf_coord, adf.sample_key, adf.leaf_corner),
    )


@dataclass
class FaceJumps:
    """Both sides of every fine-leaf face that borders a coarser leaf, at a few points per face.

    Attributes:
        points: (M, 3) float64 lattice-space points on the faces (finest cell = 1).
        fine, coarse: (M,) int64 the leaf on the fine side and on the coarse side.
        fine_value, coarse_value: (M,) float64 each side's trilinear interpolant at the point (mesh units).
        faces: number of coarse/fine faces found.
    """

    points: np.ndarray
    fine: np.ndarray
    coarse: np.ndarray
    fine_value: np.ndarray
    coarse_value: np.ndarray
    faces: int

    @property
    def jump(self) -> np.ndarray:
        """(M,) |fine - coarse|: the crack's height at each point, mesh units."""
        return np.abs(self.fine_value - self.coarse_value)

    @property
    def gap(self) -> np.ndarray:
        """(M,) bool: the two sides disagree on the sign, so the point lies between the two
        pieces of the iso-surface that do not meet (the crack itself)."""
        return np.sign(self.fine_value) != np.sign(self.coarse_value)


def face_jumps(adf: ADF, points_per_face: int = 4, seed: int = 0) -> FaceJumps:
    """Evaluate both sides of every face between a leaf and a coarser neighbour.

    Faces are visited from the fine side: for each leaf and each of its six
    faces, the finest cell just across the face centre names the neighbour;
    where that leaf is coarser, the face's four corners and
    ``points_per_face`` random points strictly inside it are evaluated with
    the fine leaf's and the coarse leaf's own interpolants. Both restrictions
    to the fine face are bilinear, so their difference is bilinear too: its
    largest magnitude is at a corner (``jump.max()`` is exact), and four
    generic interior points decide whether it vanishes on the whole face.
    """
    rng = np.random.default_rng(seed)
    n = 1 << adf.max_level
    span = _span(adf)
    coord = adf.leaf_coord * span[:, None]  # lattice-space low corner of every leaf
    pts, fine, coarse = [], [], []
    faces = 0
    for axis, side in FACES:
        across = coord.copy()
        across[:, axis] += np.where(side == 1, span, -1)
        # Finest cell across the face centre (other axes at the centre, rounded down).
        for other in {0, 1, 2} - {int(axis)}:
            across[:, other] += span // 2
        inside = (across[:, axis] >= 0) & (across[:, axis] < n)
        leaf = np.flatnonzero(inside)
        nb = _leaf_at_lattice(adf, across[leaf])
        coarser = adf.leaf_level[nb] < adf.leaf_level[leaf]
        leaf, nb = leaf[coarser], nb[coarser]
        faces += len(leaf)
        if not len(leaf):
            continue
        k = points_per_face + 4
        uv = np.empty((len(leaf), k, 3))
        others = [a for a in range(3) if a != axis]
        uv[:, :4, others[0]] = (0.0, 1.0, 0.0, 1.0)  # the face's four corners
        uv[:, :4, others[1]] = (0.0, 0.0, 1.0, 1.0)
        uv[:, 4:] = rng.uniform(0.05, 0.95, size=(len(leaf), points_per_face, 3))
        uv[..., axis] = float(side)
        p = coord[leaf][:, None, :] + uv * span[leaf][:, None, None]
        pts.append(p.reshape(-1, 3))
        fine.append(np.repeat(leaf, k))
        coarse.append(np.repeat(nb, k))
    if pts:
        p, f, c = np.concatenate(pts), np.concatenate(fine), np.concatenate(coarse)
    else:
        p, f, c = np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros(0, np.int64)
    return FaceJumps(p, f, c, leaf_values_at(adf, f, p), leaf_values_at(adf, c, p), faces)
