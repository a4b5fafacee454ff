"""Remedy (b) of the cracks study: subdivide the largest leaves at the cracks until they are below eps.

The seed (4.4.1): "a possible solution would be to subdivide the largest
leaves of the ADF, which cause the largest discontinuities, until the cracks
become smaller than eps". :func:`refine_cracks` does exactly that, round by
round: measure the jump on every coarse/fine face (``core.crack_free``),
split every coarse leaf whose face jumps by more than eps where the
iso-surface may pass (the smaller side's |value| within the jump), query the
exact distance at the new corners, repeat.
"""

from __future__ import annotations

import numpy as np


def split_leaves(adf, split: np.ndarray, distance):
    """A copy of ``adf`` with the leaves marked in ``split`` (N,) bool replaced by their 8 children.

    Old samples keep their values; the new corners get the exact signed
    distance (the values a build would have given them).
    """
    from adf_addon.core import ADF, lattice

    split = np.asarray(split, dtype=bool) & (adf.leaf_level < adf.max_level)
    counts = np.where(split, 8, 1)
    # Depth-first order: a split leaf's 8 children (Morton order) take its place in the sequence.
    level = (np.repeat(adf.leaf_level, counts) + np.repeat(split, counts)).astype(np.uint8)
    L = adf.max_level
    span = np.left_shift(np.int64(1), 3 * (L - level.astype(np.int64)))
    start = np.concatenate([[0], np.cumsum(span)[:-1]])
    coord = lattice.morton_decode(start) >> (L - level.astype(np.int64))[:, None]
    keys, corner = lattice.distinct_corners(level, coord, L)
    at = np.minimum(np.searchsorted(adf.sample_key, keys), adf.sample_count - 1)
    known = adf.sample_key[at] == keys
    values = np.empty(len(keys), dtype=np.float32)
    values[known] = adf.sample_value[at[known]]
    new_points = adf.origin + lattice.lattice_of_keys(keys[~known], L) * adf.finest_cell
    values[~known] = distance.signed(new_points)
    info = {**adf.info, "split_queries": int(adf.info.get("split_queries", 0) + (~known).sum())}
    return ADF(adf.origin, adf.size, L, adf.kind, level, values, dict(adf.params), info,
               derived=(coord, keys, corner))


def crack_leaves(adf, eps: float) -> np.ndarray:
    """(K,) indices of coarse leaves with a face jump above ``eps`` where the iso-surface may pass."""
    from adf_addon.core.crack_free import face_jumps

    fj = face_jumps(adf)
    near = np.minimum(np.abs(fj.fine_value), np.abs(fj.coarse_value)) <= fj.jump
    return np.unique(fj.coarse[near & (fj.jump > eps)])


def refine_cracks(adf, distance, eps: float, max_rounds: int = 8):
    """Split crack leaves round by round until no jump near the surface exceeds ``eps``.

    Returns ``(adf, rounds)``: the refined ADF and one dict per round
    (leaves split, leaves and samples after).
    """
    rounds = []
    for _ in range(max_rounds):
        bad = crack_leaves(adf, eps)
        if not len(bad):
            break
        split = np.zeros(adf.leaf_count, dtype=bool)
        split[bad] = True
        adf = split_leaves(adf, split, distance)
        rounds.append({"split": int(len(bad)), "leaves": adf.leaf_count, "samples": adf.sample_count})
    rounds.append({"remaining": int(len(crack_leaves(adf, eps)))})
    return adf, rounds
