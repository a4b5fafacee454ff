"""CPU reference reconstruction: the oracle the GPU code is checked against.

``sample(adf, points)`` finds the leaf that holds each point (one
``searchsorted`` over the leaves' Morton starts) and interpolates its 8 corner
samples trilinearly; ``gradient`` differentiates that interpolant.

A *sheet leaf* (:mod:`.sheets`: its corners lie on both sides of a sheet)
interpolates the signed distance to its sheet instead, ``σ_c (v_c + T)`` with
``σ_c = -1`` on the back side (bit ``c`` of its side mask) and ``T`` the
shell's half thickness, and returns ``min(plain, |trilinear| - T)``: equal
to the plain interpolant at its corners and on every face whose corners lie on
one side (so the field stays C0 across leaves), and a shell of any thickness
``2T`` around the sheet, which the plain interpolant of the V-shaped
``|d| - T`` cannot hold between two lattice planes. (Where all ``v + T >= 0``
the shell term is the smaller inside the leaf, by convexity of ``|.|``; the
min keeps a corner inside a closed part — the solid a sheet is attached to —
inside.)

A *rim leaf* (:mod:`.rims`: it holds the end of a sheet) interpolates three
more per-corner channels, ``x`` (signed distance to its sheet's plane) and
``e1``, ``e2`` (in-plane signed distances to the outline's lines), and returns
``min(plain, sqrt(x^2 + max(e, 0)^2) - T)`` with ``e = max(e1, e2)`` (``min``
at a concave vertex): beside a straight rim the exact distance to the shell of
a half-plane, a lower bound of it beyond a convex vertex, so the shell ends
where the mesh's outline does (and the tracer draws the sheet itself there,
``shaders/trace.frag.glsl``).

Points outside the cube are clamped onto it and the distance to the cube is
added: a value that stays a conservative step for a sphere tracer (it never
exceeds the true distance to the surface by more than the field's own error)
while keeping the function continuous.
"""

from __future__ import annotations

import numpy as np

from . import lattice
from .adf import ADF, CONCAVE


def locate(adf: ADF, points: np.ndarray):
    """Find the leaf of each point.

    Args:
        points: (N, 3) float, mesh coordinates.

    Returns:
        ``(leaf, t, outside)``: leaf index (N,) int64; local coordinates
        ``t`` (N, 3) float64 in [0, 1] inside that leaf; ``outside`` (N,)
        float64 distance from the point to the cube (0 inside).
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = 1 << adf.max_level
    u = (p - adf.origin) / adf.finest_cell
    uc = np.clip(u, 0.0, float(n))
    outside = np.linalg.norm(u - uc, axis=1) * adf.finest_cell
    fine = np.minimum(np.floor(uc).astype(np.int64), n - 1)
    leaf = np.searchsorted(adf.leaf_start, lattice.morton_encode(fine), side="right") - 1
    span = np.left_shift(np.int64(1), adf.max_level - adf.leaf_level[leaf].astype(np.int64))
    t = (uc - adf.leaf_coord[leaf] * span[:, None]) / span[:, None]
    return leaf, np.clip(t, 0.0, 1.0), outside


def trilinear_weights(t: np.ndarray) -> np.ndarray:
    """(N, 8) trilinear weights of local coordinates (N, 3); corner = dx + 2dy + 4dz."""
    w = np.ones((len(t), 8))
    for c in range(8):
        for axis in range(3):
            bit = lattice.CORNER_OFFSETS[c, axis]
            w[:, c] *= t[:, axis] if bit else 1.0 - t[:, axis]
    return w


def side_signs(mask: np.ndarray) -> np.ndarray:
    """(K, 8) float64 σ of (K,) uint8 side masks: -1 where bit ``c`` is set, else +1."""
    bits = (np.asarray(mask, dtype=np.int64)[:, None] >> np.arange(8)) & 1
    return 1.0 - 2.0 * bits


def sheet_corners(adf: ADF, leaf: np.ndarray, values: np.ndarray):
    """``(sel, x)``: which of the (N,) ``leaf`` are sheet leaves, and their (K, 8) corners ``σ (v + T)``."""
    if not adf.sheet_count:
        return np.zeros(len(leaf), dtype=bool), np.zeros((0, 8))
    mask = adf.leaf_sheet_mask[leaf]
    sel = mask != 0
    return sel, side_signs(mask[sel]) * (values[sel] + adf.sheet_half)


def rim_corners(adf: ADF, leaf: np.ndarray):
    """``(sel, x, e1, e2, code)``: which of the (N,) ``leaf`` are rim leaves, their (K, 8) ``x``, ``e1``, ``e2``
    corners and (K,) codes (:data:`.rims.MIXED`, :data:`.rims.CONCAVE`)."""
    if not adf.rim_count:
        z = np.zeros((0, 8))
        return np.zeros(len(leaf), dtype=bool), z, z, z, np.zeros(0, dtype=np.int64)
    row = adf.leaf_rim_index[leaf]
    sel = row >= 0
    v = adf.rim_value[row[sel]].astype(np.float64)
    return sel, v[:, :8], v[:, 8:16], v[:, 16:], adf.rim_code[row[sel]].astype(np.int64)


def rim_outline(e1: np.ndarray, e2: np.ndarray, code: np.ndarray) -> np.ndarray:
    """A rim leaf's interpolated outline channel: ``max(e1, e2)``, ``min`` where ``code`` says concave."""
    return np.where(code & CONCAVE, np.minimum(e1, e2), np.maximum(e1, e2))


def rim_shell(x: np.ndarray, e: np.ndarray) -> np.ndarray:
    """A rim leaf's distance to its sheet from interpolated ``x`` and ``e``: ``sqrt(x^2 + max(e, 0)^2)``."""
    return np.sqrt(x * x + np.maximum(e, 0.0) ** 2)


def rim_field(x: np.ndarray, e: np.ndarray, half: float) -> np.ndarray:
    """A rim leaf's shell term: ``sqrt(x^2 + max(e, 0)^2) - T``, the distance to the sheet's shell beside its
    outline's lines."""
    return rim_shell(x, e) - half


def rim_shell_value(w: np.ndarray, x: np.ndarray, e1: np.ndarray, e2: np.ndarray, code: np.ndarray,
                    half: float) -> np.ndarray:
    """(K,) rim leaves' shell term at trilinear weights ``w`` (K, 8), from their (K, 8) corners and (K,) codes."""
    e = rim_outline(np.einsum("nc,nc->n", w, e1), np.einsum("nc,nc->n", w, e2), code)
    return rim_field(np.einsum("nc,nc->n", w, x), e, half)


def rim_shell_gradient(t: np.ndarray, x: np.ndarray, e1: np.ndarray, e2: np.ndarray, code: np.ndarray,
                       plain: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    """``(shell (K,) bool, g (K, 3))`` of rim leaves at local ``t`` (K, 3): where their shell term is below the
    plain interpolant ``plain`` (K,), and its gradient per unit of the leaf's edge,
    ``(x grad x + e+ grad e) / length``, ``e`` being ``e1`` or ``e2``, whichever the max / min takes."""
    w = trilinear_weights(t)
    xs = np.einsum("nc,nc->n", w, x)
    a, b = np.einsum("nc,nc->n", w, e1), np.einsum("nc,nc->n", w, e2)
    e_raw = rim_outline(a, b, code)
    es = np.maximum(e_raw, 0.0)
    shell = rim_field(xs, e_raw, half) < plain
    ge = np.where((e_raw != a)[:, None], trilinear_gradient(e2, t), trilinear_gradient(e1, t))
    g = (xs[:, None] * trilinear_gradient(x, t) + es[:, None] * ge) / np.maximum(rim_shell(xs, es), 1e-300)[:, None]
    return shell, g


def sample(adf: ADF, points: np.ndarray) -> np.ndarray:
    """(N,) float64 reconstructed signed distance at (N, 3) mesh-space ``points``."""
    leaf, t, outside = locate(adf, points)
    values = adf.sample_value[adf.leaf_corner[leaf]].astype(np.float64)
    w = trilinear_weights(t)
    d = np.einsum("nc,nc->n", w, values)
    sel, x = sheet_corners(adf, leaf, values)
    if sel.any():
        d[sel] = np.minimum(d[sel], np.abs(np.einsum("nc,nc->n", w[sel], x)) - adf.sheet_half)
    sel, x, e1, e2, code = rim_corners(adf, leaf)
    if sel.any():
        d[sel] = np.minimum(d[sel], rim_shell_value(w[sel], x, e1, e2, code, adf.sheet_half))
    return d + outside


def gradient(adf: ADF, points: np.ndarray) -> np.ndarray:
    """(N, 3) float64 gradient (mesh units) of the leaf's trilinear interpolant at ``points``.

    Not normalised: its length is about 1 near the surface of a good ADF.
    """
    leaf, t, _ = locate(adf, points)
    v = adf.sample_value[adf.leaf_corner[leaf]].astype(np.float64)  # (N, 8)
    sel, x = sheet_corners(adf, leaf, v)
    if sel.any():
        # min(plain, |trilinear(x)| - T): where the shell is the smaller, the gradient of x's
        # interpolant times its sign.
        w = trilinear_weights(t[sel])
        xs = np.einsum("nc,nc->n", w, x)
        shell = np.abs(xs) - adf.sheet_half < np.einsum("nc,nc->n", w, v[sel])
        side = np.where(xs < 0, -1.0, 1.0)
        v[np.flatnonzero(sel)[shell]] = (x * side[:, None])[shell]
    g = trilinear_gradient(v, t)
    sel, x, e1, e2, code = rim_corners(adf, leaf)
    if sel.any():  # where the shell term is the smaller, its gradient
        idx = np.flatnonzero(sel)
        plain = np.einsum("nc,nc->n", trilinear_weights(t[idx]), v[idx])
        shell, g_shell = rim_shell_gradient(t[idx], x, e1, e2, code, plain, adf.sheet_half)
        g[idx[shell]] = g_shell[shell]
    cell = adf.finest_cell * np.left_shift(np.int64(1), adf.max_level - adf.leaf_level[leaf].astype(np.int64))
    return g / cell[:, None]


def trilinear_gradient(v: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N, 3) d/dt of the trilinear interpolant of (N, 8) corner values ``v`` at local ``t`` (N, 3)."""
    g = np.zeros((len(t), 3))
    for axis in range(3):
        others = [a for a in range(3) if a != axis]
        for c in range(8):
            bits = lattice.CORNER_OFFSETS[c]
            w = np.where(bits[axis], 1.0, -1.0) * np.ones(len(t))
            for a in others:
                w = w * (t[:, a] if bits[a] else 1.0 - t[:, a])
            g[:, axis] += w * v[:, c]
    return g


def leaf_level_at(adf: ADF, points: np.ndarray) -> np.ndarray:
    """(N,) int level of the leaf holding each point."""
    return adf.leaf_level[locate(adf, points)[0]].astype(np.int64)
