"""Triangle meshes as the ADF builder receives them: validated and repaired.

A :class:`Mesh` holds ``vertices`` (V, 3) float64 and ``faces`` (F, 3) int64.
Everything that would crash the distance library (libigl segfaults on
out-of-range indices) or silently give a wrong field is caught here:

* empty meshes, wrong shapes, non-integer or out-of-range indices and
  non-finite coordinates referenced by a face raise :class:`MeshError`;
* documented repairs, counted in :attr:`Mesh.repairs`: faces that repeat a
  vertex or have zero area are dropped (they carry no surface), and exact
  duplicate faces with the same orientation are dropped (they would count
  twice in the winding number and flip the sign around them); an inside-out
  mesh (clearly negative enclosed volume) has every face flipped. Unreferenced
  vertices are kept: they cannot affect the field, even when non-finite.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .errors import MeshError
from .tolerance import tol

#: File extensions read through trimesh.
MESH_FILE_TYPES = ("obj", "ply", "stl", "off", "glb", "gltf")


@dataclass(frozen=True)
class Mesh:
    """A validated triangle mesh.

    Attributes:
        vertices: (V, 3) float64, C-contiguous.
        faces: (F, 3) int64, C-contiguous, every index in [0, V).
        repairs: what :func:`Mesh.from_arrays` changed, e.g.
            ``{"degenerate_faces": 3, "duplicate_faces": 0}``.
    """

    vertices: np.ndarray
    faces: np.ndarray
    repairs: dict = field(default_factory=dict)

    @cached_property
    def bounds(self) -> np.ndarray:
        """(2, 3) float64, read-only: min and max corner of the referenced vertices (computed once)."""
        referenced = np.zeros(len(self.vertices), dtype=bool)
        referenced[self.faces.reshape(-1)] = True
        used = self.vertices[referenced]
        out = np.stack([used.min(axis=0), used.max(axis=0)])
        out.flags.writeable = False
        return out

    @cached_property
    def face_areas(self) -> np.ndarray:
        """(F,) float64 area of each triangle (computed once: (F, 3) temporaries are large)."""
        return _face_double_areas(self.vertices, self.faces) / 2.0

    @property
    def area(self) -> float:
        """Total surface area (float)."""
        return float(self.face_areas.sum())

    @cached_property
    def content_hash(self) -> str:
        """SHA-256 of the vertex and face bytes: equal meshes, equal hash."""
        import hashlib

        h = hashlib.sha256()
        h.update(self.vertices.tobytes())
        h.update(self.faces.tobytes())
        return h.hexdigest()

    @classmethod
    def from_arrays(cls, vertices, faces) -> Mesh:
        """Validate ``vertices`` (V, 3) and ``faces`` (F, 3) and repair what is documented."""
        try:
            v = np.asarray(vertices, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise MeshError(f"vertices are not numeric: {exc}") from None
        f_raw = np.asarray(faces)
        if v.ndim != 2 or v.shape[1] != 3:
            raise MeshError(f"vertices must have shape (V, 3), got {v.shape}")
        if f_raw.ndim != 2 or f_raw.shape[1] != 3:
            raise MeshError(f"faces must have shape (F, 3) (triangles), got {f_raw.shape}")
        if len(v) == 0 or len(f_raw) == 0:
            raise MeshError(f"mesh is empty ({len(v)} vertices, {len(f_raw)} faces): nothing to build")
        if f_raw.dtype.kind == "f":
            if not np.all(np.isfinite(f_raw)) or np.any(f_raw != np.round(f_raw)):
                raise MeshError("face indices must be integers")
        elif f_raw.dtype.kind not in "iu":
            raise MeshError(f"face indices must be integers, got dtype {f_raw.dtype}")
        f = f_raw.astype(np.int64)
        bad = (f < 0) | (f >= len(v))
        if bad.any():
            raise MeshError(
                f"{int(bad.any(axis=1).sum())} faces index vertices outside [0, {len(v)}); "
                f"first bad index {int(f[bad][0])}"
            )
        referenced = np.zeros(len(v), dtype=bool)
        referenced[f.reshape(-1)] = True
        used = np.flatnonzero(referenced)
        finite = np.all(np.isfinite(v[used]), axis=1)
        if not finite.all():
            raise MeshError(f"{int((~finite).sum())} vertices used by faces have NaN or infinite coordinates")
        repairs = {}
        repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 0] == f[:, 2])
        extent = float(np.ptp(v[used], axis=0).max()) if len(used) else 0.0
        area_floor = tol.degenerate_area_relative * max(extent, tol.min_domain_absolute) ** 2
        zero_area = _face_double_areas(v, f) <= area_floor
        keep = ~(repeated | zero_area)
        repairs["degenerate_faces"] = int((~keep).sum())
        f = f[keep]
        if len(f) == 0:
            raise MeshError("every face has zero area: the mesh has no surface to measure distance to")
        # Same-orientation duplicates: rotate each triangle so its smallest index comes first.
        rot = np.argmin(f, axis=1)
        canon = np.stack([f[np.arange(len(f)), (rot + k) % 3] for k in range(3)], axis=1)
        first = _first_of_each_row(canon, len(v))
        repairs["duplicate_faces"] = int(len(f) - len(first))
        f = f[first]
        # Inside-out meshes (every face wound clockwise) would make the winding
        # number about -1 inside, i.e. "outside": flip them when the enclosed
        # signed volume is clearly negative. Mixed orientation is left alone.
        centre = v[used].mean(axis=0)
        a, b, c = v[f[:, 0]] - centre, v[f[:, 1]] - centre, v[f[:, 2]] - centre
        volume = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
        inverted = volume < -tol.inverted_volume_relative * max(extent, tol.min_domain_absolute) ** 3
        repairs["inverted_orientation"] = bool(inverted)
        if inverted:
            f = f[:, ::-1]
        return cls(np.ascontiguousarray(v), np.ascontiguousarray(f), repairs)

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> Mesh:
        """Read a mesh file (obj, ply, stl, off, glb, gltf) through trimesh.

        Scenes are flattened with their transforms applied. Raises
        :class:`MeshError` when the file is missing, unreadable or holds no triangles.
        """
        import trimesh

        path = os.fspath(path)
        ext = os.path.splitext(path)[1].lower().lstrip(".")
        if not os.path.isfile(path):
            raise MeshError(f"mesh file not found: {path}")
        if ext not in MESH_FILE_TYPES:
            raise MeshError(f"unsupported mesh file type '.{ext}' (supported: {', '.join(MESH_FILE_TYPES)})")
        try:
            loaded = trimesh.load(path, process=False, force="mesh")
        except Exception as exc:  # trimesh raises many types for corrupt files
            raise MeshError(f"cannot read {path}: {exc}") from None
        if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
            raise MeshError(f"{path} contains no triangles")
        return cls.from_arrays(loaded.vertices, loaded.faces)


def _face_double_areas(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(F,) float64: twice the area of each triangle."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return np.linalg.norm(np.cross(b - a, c - a), axis=1)


def _first_of_each_row(rows: np.ndarray, bound: int) -> np.ndarray:
    """(K,) ascending index of the first occurrence of each distinct row of (F, 3) int64 ``rows`` in [0, bound).

    ``np.unique(rows, axis=0, return_index=True)`` without its row-as-bytes sort: rows packed into one int64
    when three indices fit in 63 bits (meshes under 2^21 vertices), else one lexsort of the columns.
    """
    if bound <= 1 << 21:
        keys = (rows[:, 0] << 42) | (rows[:, 1] << 21) | rows[:, 2]
        order = np.argsort(keys, kind="stable")
        sorted_keys = keys[order]
        new = np.ones(len(order), dtype=bool)
        new[1:] = sorted_keys[1:] != sorted_keys[:-1]
    else:
        order = np.lexsort((rows[:, 2], rows[:, 1], rows[:, 0]))
        sorted_rows = rows[order]
        new = np.ones(len(order), dtype=bool)
        new[1:] = np.any(sorted_rows[1:] != sorted_rows[:-1], axis=1)
    return np.sort(order[new])
