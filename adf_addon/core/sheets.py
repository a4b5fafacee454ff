"""Sheets: zero-thickness and sub-cell-thin parts, given a thin closed shell in the field.

A sheet (a leaf card, a Blender *Plane*, a cape, a roof plane) has no inside:
the generalized winding number stays below 0.5 on both sides, so the signed
distance is >= 0 everywhere and its samples straddle the sheet at up to half a
cell — the trilinear field never reaches the tracer's hit tolerance and the
sheet vanishes. A closed part thinner than a finest cell vanishes the same way.

Detection (:func:`detect`), per triangle: probe the winding number at the
centroid pushed ``offset`` along the unit normal to each side (the oracle's
two-pass sign test: 2 winding numbers per triangle). A triangle of a
closed part thicker than ``offset`` has one probe inside (w > 0.5) and one
outside; a triangle is a *sheet* when both probes are outside (w < 0.5 on both
sides). That covers open sheets (w -> +-0.5 at the surface, just below 0.5 on
the inner side), closed parts thinner than ``offset`` (the inner probe comes
out on the far side) and the thin margin of an open scan's rim where the
winding number's cap meets the surface tangentially. Triangles buried inside a
solid (both probes inside) are not sheets: they cannot be seen. ``offset`` is
the shell thickness but never less than one finest cell.

Field (:class:`SheetField`): ``f = min(d_signed, d_sheet - thickness / 2)``
with ``d_sheet`` the exact unsigned distance to the sheet triangles only (a
second libigl AABB over that subset). It is 1-Lipschitz like ``d_signed`` (a
min of 1-Lipschitz functions), so the builder's crossing test, the surface
rule and a sphere tracer's step stay valid; it equals ``d_signed`` wherever no
sheet triangle is within ``thickness / 2`` + |d|, so closed parts are not
offset away from sheets. The field is built into the ADF's samples.

Sheet leaves (:func:`side_masks`): samples alone cannot hold a shell thinner
than about a cell — between two lattice planes ``a`` and ``h - a`` from a
sheet the trilinear interpolant of ``|d| - T`` dips to ``min(a, h - a) - T``.
So every leaf whose corners lie on both sides of a sheet also stores a side
mask, and reconstructs ``min(plain, |trilinear(σ (v + T))| - T)``
(:mod:`.sampling`): ``σ (v + T)`` is the signed distance to the sheet, whose
interpolant crosses 0 on the sheet, so the shell holds at any thickness.

Default thickness (``BuildParams.thickness = None``):
``tol.sheet_thickness_cells`` (0.05) finest cell, chosen by the picture (a
grazing view shows the shell's thickness plus the tracer's tolerance).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import lattice
from .components import connected_labels_numpy
from .distance import SignedDistance, closest_in_chunks
from .mesh import Mesh
from .tolerance import tol

#: Parts reported individually in the stats (largest first).
MAX_REPORTED_PARTS = 8
#: Sheet triangles listed by index in the summary (``face_list``), so an incremental rebuild
#: (:mod:`.rebuild`) knows the previous classification without probing every triangle again; a mesh
#: with more (a Plane of thousands of sheet faces) is re-probed.
MAX_LISTED_FACES = 4096


@dataclass(frozen=True)
class Sheets:
    """Which triangles of a mesh are sheets.

    Attributes:
        faces: (F,) bool, True for a sheet triangle (neither of its two probes inside).
        offset: probe distance from the centroid along the normal, mesh units.
    """

    faces: np.ndarray
    offset: float

    @property
    def count(self) -> int:
        return int(np.count_nonzero(self.faces))

    def summary(self, mesh: Mesh, thickness: float) -> dict:
        """JSON-able facts: how many triangles, how much area, and where (up to 8 parts, largest first)."""
        idx = np.flatnonzero(self.faces)
        area = mesh.face_areas
        out = {
            "faces": int(len(idx)),
            "area": float(area[idx].sum()),
            "area_fraction": float(area[idx].sum() / max(area.sum(), 1e-300)),
            "thickness": float(thickness),
            "probe_offset": float(self.offset),
            "parts": 0,
            "largest_parts": [],
        }
        if len(idx) <= MAX_LISTED_FACES:
            out["face_list"] = idx.tolist()
        if not len(idx):
            return out
        labels = _components(mesh.faces[idx])
        parts = []
        for label in np.unique(labels):
            members = idx[labels == label]
            pts = mesh.vertices[mesh.faces[members].ravel()]
            parts.append({
                "faces": int(len(members)),
                "area": float(area[members].sum()),
                "bounds": [pts.min(axis=0).tolist(), pts.max(axis=0).tolist()],
            })
        parts.sort(key=lambda p: -p["area"])
        out["parts"] = len(parts)
        out["largest_parts"] = parts[:MAX_REPORTED_PARTS]
        return out


def detect(mesh: Mesh, distance: SignedDistance, offset: float) -> Sheets:
    """Classify every triangle of ``mesh`` as sheet or not (see the module docstring).

    Args:
        mesh: the mesh ``distance`` was built for.
        distance: its oracle (the winding-number tree is reused).
        offset: probe distance, mesh units (> 0).
    """
    v, f = mesh.vertices, mesh.faces
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    normal = np.cross(b - a, c - a)
    normal /= np.maximum(np.linalg.norm(normal, axis=1), 1e-300)[:, None]
    centroid = (a + b + c) / 3.0
    # The oracle's own two-pass sign test (coarse winding number, reference accuracy near 0.5). The back
    # probe first: on a consistently oriented surface it is inside for nearly every triangle, which is then
    # no sheet, and only the rest probe their front (half the winding numbers: 1.2 s of 2.4 s on 1.1 M
    # triangles, measured).
    sheet = ~distance.inside(distance._local(centroid - offset * normal))
    ask = np.flatnonzero(sheet)
    if len(ask):
        sheet[ask] = ~distance.inside(distance._local(centroid[ask] + offset * normal[ask]))
    return Sheets(faces=sheet, offset=float(offset))


def resolve_thickness(thickness: float | None, finest_cell: float) -> float:
    """Shell thickness in mesh units: ``None`` → ``tol.sheet_thickness_cells`` finest cells; 0 → off."""
    if thickness is None:
        return tol.sheet_thickness_cells * finest_cell
    return float(thickness)


def probe_offset(thickness: float, finest_cell: float) -> float:
    """Probe distance of :func:`detect`: parts thinner than this are sheets (at least one finest cell)."""
    return max(float(thickness), finest_cell)


class SheetField(SignedDistance):
    """``min(d_signed, d_sheet - thickness / 2)``: the signed distance with a closed shell around sheets.

    Shares the trees of the plain oracle it wraps (nothing of the mesh is
    rebuilt) and adds one AABB over the sheet triangles. ``unsigned`` and
    ``winding_number`` stay the mesh's own; ``signed`` is the field the ADF
    samples.
    """

    def __init__(self, base: SignedDistance, sheets: Sheets, thickness: float):
        from .libigl import igl_module

        igl = igl_module()  # works without scipy, which the extension does not ship
        self.__dict__.update(base.__dict__)
        self.base = base
        self.sheets = sheets
        self.thickness = float(thickness)
        self._sheet_f = np.ascontiguousarray(self._f[sheets.faces])
        self._sheet_tree = igl.AABB()
        self._sheet_tree.init(self._v, self._sheet_f)

    def sheet_closest(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(distance (N,), sheet triangle (N,), closest point (N, 3))`` of (N, 3) mesh-space ``points`` to the
        sheet triangles only (the triangle indexes ``_sheet_f``; the point in mesh space)."""
        d, face, q = closest_in_chunks(self._sheet_tree, self._v, self._sheet_f, self._local(points))
        return d, face, q + self.center

    def sheet_distance(self, points) -> np.ndarray:
        """(N,) exact distance of (N, 3) mesh-space ``points`` to the sheet triangles only."""
        return self.sheet_closest(points)[0]

    def near_sheet(self, points, margin: float) -> np.ndarray:
        """(N,) bool: are (N, 3) ``points`` within the shell's half thickness + ``margin``·√3 of a sheet triangle?"""
        return self.sheet_distance(points) <= 0.5 * self.thickness + np.sqrt(3.0) * margin

    def signed(self, points, progress=None) -> np.ndarray:
        """(N,) float64 ``min(d_signed, d_sheet - thickness / 2)`` of (N, 3) ``points``; negative inside."""
        return self.signed_and_margin(points, progress=progress)[0]

    def signed_and_margin(self, points, inherited=None, progress=None):
        """The plain oracle's ``(d, margin)`` with the shell applied to ``d``.

        Where the shell changes the value, the margin (the winding number's
        certified distance from 1/2, which lets the sample cache hand a sign on
        to points within |value| of a sample) is set to 0, no certificate: the
        shell's value is not a distance to the nearest triangle. Elsewhere the
        value is the plain signed distance, so the certificate stays valid. An
        inherited sign is the winding number's, which the plain oracle applies
        before the shell is.
        """
        d, margin = self.base.signed_and_margin(points, inherited=inherited, progress=progress)
        self.queries, self.winding_queries = self.base.queries, self.base.winding_queries
        shell = self.sheet_distance(np.asarray(points, dtype=np.float64).reshape(-1, 3)) - 0.5 * self.thickness
        moved = shell < d
        d[moved] = shell[moved]
        margin[moved] = 0.0
        return d, margin


def sheet_field(distance: SignedDistance, thickness: float, finest_cell: float):
    """``(field, sheets)``: the oracle an ADF with this shell ``thickness`` samples, and the classification.

    ``field`` is the plain oracle itself when ``thickness`` is 0 (off; ``sheets``
    is then None) or no triangle is a sheet. Memoised on the plain oracle
    (detection costs two winding numbers per triangle), so a build and the
    error measurement after it share one classification.
    """
    base = getattr(distance, "base", distance)
    if thickness <= 0:
        return base, None
    offset = probe_offset(thickness, finest_cell)
    memo = base.__dict__.setdefault("_sheet_fields", {})
    key = (float(thickness), float(offset))
    if key not in memo:
        sheets = detect(base.mesh, base, offset)
        memo[key] = (SheetField(base, sheets, thickness) if sheets.count else base, sheets)
    return memo[key]


def field_of(adf, distance: SignedDistance) -> SignedDistance:
    """The exact field ``adf`` was sampled from (its recorded shell, if any), for error measurements."""
    recorded = (adf.info or {}).get("sheets") or {}
    if not recorded.get("faces"):
        return getattr(distance, "base", distance)
    return sheet_field(distance, recorded["thickness"], adf.finest_cell)[0]


def _components(faces: np.ndarray) -> np.ndarray:
    """(k,) int64 labels of the vertex-connected parts of ``faces`` (k, 3).

    numpy only (union by minimum label, then pointer jumping): the Blender
    extension ships no scipy (see :mod:`.libigl`).
    """
    _, inverse = np.unique(faces.ravel(), return_inverse=True)
    corner = inverse.reshape(-1, 3).astype(np.int64)
    k = len(faces)
    # Nodes: faces 0..k-1, then their vertices; each face joined to its three vertices.
    a = np.repeat(np.arange(k, dtype=np.int64), 3)
    b = k + corner.ravel()
    return connected_labels_numpy(k + int(corner.max()) + 1, a, b)[:k]


# ------------------------------------------------------------------ sheet leaves
#: A corner votes for its leaf's sides only when its direction to the closest sheet point is within
#: about 41° of the leaf's reference normal: a corner *over* the sheet, not one beside its rim (whose
#: closest point is on the rim), so leaves beside a rim never become sheet leaves.
OVER_COS = 0.75
BESIDE_COS = 0.5
#: A leaf whose interpolated signed distance to the sheet misses the exact one at its centre by more
#: than this fraction of its edge stays plain (the sheet is not close to planar across it). Measured
#: misses: the flat disc 0.09 at most; a plate 0.43 cell thick 0.22 (its faces' distances differ by
#: the thickness); the mixed mesh 0.013 at the 99th percentile; a level-4 leaf of the bunny holding
#: a 2-triangle sheet at a hole's rim 0.62 (it broke the surface ADF's relative bound off max level).
CENTRE_TOLERANCE = 0.3


def side_masks(adf, field: SheetField) -> tuple[np.ndarray, np.ndarray]:
    """``(sheet_leaf (K,) int32, sheet_mask (K,) uint8)``: the leaves of ``adf`` that straddle a sheet.

    Per candidate leaf (one whose nearest corner is within its diagonal of
    the surface): the reference normal ``n`` is the normal of the sheet
    triangle closest to the leaf's centre; each corner's side is the sign of
    ``(p - q) . n``, ``q`` its closest sheet point. A leaf is a sheet leaf
    when corners *over* the sheet (sheet-dominated samples, ``v = d_sheet - T``,
    whose direction ``p - q`` is within :data:`OVER_COS` of ``n``) lie on both
    sides and no corner lies beside the sheet's rim (:data:`BESIDE_COS`).
    The interpolated signed distance must also match the exact one at the
    leaf's centre within :data:`CENTRE_TOLERANCE` of its edge (a sheet much
    smaller than the leaf is not planar across it).
    (A corner inside a closed part, ``v + T < 0``, is harmless: the leaf's
    field is ``min(plain, shell)``, :func:`.sampling.sample`.)
    Bit ``c`` of the mask is set for a back-side corner; flipping every bit
    gives the same field (``|.|``), so the orientation of the sheet does not
    matter — which is why a closed part thinner than a cell (the two faces of
    a plate, whose normals point apart) works like an open sheet.
    """
    half = 0.5 * field.thickness
    span = adf.finest_cell * np.left_shift(np.int64(1), adf.max_level - adf.leaf_level.astype(np.int64))
    slack = 1e-6 * adf.size  # float32 rounding of the samples
    v_s, f_s = field._v, field._sheet_f
    if not len(f_s):
        return np.zeros(0, np.int32), np.zeros(0, np.uint8)
    # Only leaves that can hold a sheet-dominated corner: such a corner p has d_sheet(p) = v_p + T, and
    # d_sheet(p) is at least the distance from the leaf's box to the sheet triangles' bounding box. A
    # scan with a few sheet triangles at a hole (the bunny: 2) then checks a few leaves, not every
    # leaf near its surface (1 s and 760 MB before this filter, same masks).
    corners_s = v_s[f_s].reshape(-1, 3) + field.center
    box_lo, box_hi = corners_s.min(axis=0), corners_s.max(axis=0)
    leaf_lo = adf.origin + adf.leaf_coord * span[:, None]
    gap = np.sqrt((np.maximum(np.maximum(box_lo - (leaf_lo + span[:, None]), leaf_lo - box_hi), 0.0) ** 2).sum(axis=1))
    # A near-surface leaf (smallest corner + T/2 within its diagonal, below) has every corner within two
    # diagonals (+ T/2) of the surface: the gap test then keeps only leaves that close to the sheets'
    # box, whose corner values are read (not every leaf's).
    cand = np.flatnonzero(gap <= 2.0 * np.sqrt(3.0) * span * (1.0 + 1e-6) + 4.0 * slack)
    all_values = adf.leaf_corner_values(cand)
    near = all_values.min(axis=1) + half <= np.sqrt(3.0) * span[cand]
    reach = all_values.max(axis=1).astype(np.float64) + half
    keep = near & (gap[cand] <= reach + 2.0 * slack + 1e-6 * np.abs(reach))
    cand, all_values = cand[keep], all_values[keep]
    if not len(cand):
        return np.zeros(0, np.int32), np.zeros(0, np.uint8)
    values = all_values.astype(np.float64)  # (K, 8)
    corners = adf.leaf_corner[cand]
    uniq, pos = np.unique(corners, return_inverse=True)
    pos = pos.reshape(-1, 8)
    normal = np.cross(v_s[f_s[:, 1]] - v_s[f_s[:, 0]], v_s[f_s[:, 2]] - v_s[f_s[:, 0]])
    normal /= np.maximum(np.linalg.norm(normal, axis=1), 1e-300)[:, None]

    p = adf.origin + lattice.lattice_of_keys(adf.sample_key[uniq], adf.max_level) * adf.finest_cell
    dist, _, q = field.sheet_closest(p)
    offset = p - q
    direction = offset / np.maximum(dist, 1e-300)[:, None]
    direction[dist <= slack] = 0.0  # on the sheet: either side (its shell value is 0)
    dominated = np.abs(adf.sample_value[uniq].astype(np.float64) - (dist - half)) <= slack + 1e-6 * np.abs(dist)

    centre = adf.origin + (adf.leaf_coord[cand] + 0.5) * span[cand, None]
    dist_c, face_c, _ = field.sheet_closest(centre)
    ref = normal[face_c]  # (K, 3)
    dots = np.einsum("kcx,kx->kc", direction[pos], ref)
    over = dominated[pos] & (np.abs(dots) >= OVER_COS)
    back = dots < 0
    is_sheet = (over & back).any(axis=1) & (over & ~back).any(axis=1)
    # Beside the rim (a corner whose closest point is the rim, far off the normal) the distance to the
    # sheet is no signed distance to its plane: such leaves stay plain (the rim ends within a cell).
    on = np.linalg.norm(direction[pos], axis=2) == 0
    is_sheet &= ((np.abs(dots) >= BESIDE_COS) | on).all(axis=1)
    # The signed distance to the sheet must be about trilinear over the leaf (a flat or gently curved
    # sheet across it): checked at the centre, where the interpolant is the corners' mean. A sheet much
    # smaller than the leaf (a few triangles at a scan's hole) is not, and the plain field stays.
    x_centre = np.mean(np.where(back, -1.0, 1.0) * (values + half), axis=1)
    is_sheet &= np.abs(np.abs(x_centre) - dist_c) <= CENTRE_TOLERANCE * span[cand]
    mask = np.packbits(back[is_sheet], axis=1, bitorder="little")[:, 0]
    keep = (mask != 0) & (mask != 255)
    return cand[is_sheet][keep].astype(np.int32), mask[keep].astype(np.uint8)


def attach_side_masks(adf, field) -> None:
    """Give ``adf`` its rim leaves and sheet leaves (in place) when ``field`` is a :class:`SheetField`; a no-op
    otherwise. A leaf that holds a rim (:mod:`.rims`) is a rim leaf, never also a sheet leaf."""
    if not isinstance(field, SheetField):
        return
    from .rims import rim_channels

    rim_leaf, rim_value, rim_code = rim_channels(adf, field)
    leaf, mask = side_masks(adf, field)
    plain = ~np.isin(leaf, rim_leaf)
    adf.sheet_leaf, adf.sheet_mask, adf.sheet_half = leaf[plain], mask[plain], 0.5 * field.thickness
    adf.rim_leaf, adf.rim_value, adf.rim_code = rim_leaf, rim_value, rim_code
    for cached in ("leaf_sheet_mask", "leaf_rim_index"):
        adf.__dict__.pop(cached, None)
    adf._validate_sheets()
    adf._validate_rims()
