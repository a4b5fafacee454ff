"""ADF → triangle mesh at any iso level: watertight, manifold, outward-oriented, adaptive.

Method (chosen by measurement, see ``docs/benchmarks/outputs.md``): the ADF's
narrow band around ``iso`` on its finest lattice (:mod:`.band`, pure numpy)
becomes an OpenVDB level set (:mod:`.level_set`) and OpenVDB's
``volumeToMesh`` meshes it with *adaptivity*: a dual (one vertex per voxel)
mesh of the whole band, so leaves of different levels cannot crack it — the
band is one uniform grid, filled from whichever leaf covers each point —
and flat regions are merged into larger polygons. Quads are split along
their shorter diagonal.

Open scans come out closed: the ADF's sign comes from the generalized
winding number, so its zero level caps the scan's holes, and the mesh
follows it.

Coordinates: the grid is meshed in index space (voxel size 1, float32 is
exact to ~1e-4 voxel) and mapped to the object's local space in float64,
so a mesh far from the origin keeps its precision.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.adf import ADF
from ..core.errors import ADFError, ParameterError
from .band import Band, narrow_band
from .level_set import band_grid

#: Default OpenVDB adaptivity (0: one quad per crossed voxel face; 1: coarsest). Measured on the
#: level-8 bunny and Spot (docs/benchmarks/outputs.md): 0.1 gives 9.5-16x fewer triangles than 0 with
#: the largest input-to-output distance still under 1.5 finest cells (1.16 and 0.97); at 0.3 it is 1.8-1.9.
DEFAULT_ADAPTIVITY = 0.1
#: Band half-width (finest cells) the mesher reads; 3 is OpenVDB's level-set default.
MESH_HALF_WIDTH = 3.0


class EmptyMeshError(ADFError):
    """The requested level set is empty (iso outside the field's range)."""


def field_range(adf: ADF) -> tuple[float, float]:
    """``(min, max)`` of the stored samples: the trilinear field never leaves it inside the cube."""
    return float(adf.sample_value.min()), float(adf.sample_value.max())


def check_options(adf: ADF, iso: float, adaptivity: float) -> None:
    """Raise :class:`ParameterError` / :class:`EmptyMeshError` before any work."""
    if not math.isfinite(iso):
        raise ParameterError(f"iso must be a finite number, got {iso!r}")
    if not (0.0 <= adaptivity <= 1.0):
        raise ParameterError(f"adaptivity must be in [0, 1], got {adaptivity!r}")
    lo, hi = field_range(adf)
    if not (lo < iso < hi):
        raise EmptyMeshError(
            f"iso {iso:.6g} is outside the field's range [{lo:.6g}, {hi:.6g}]: that level set is empty"
        )


def adf_to_mesh(adf: ADF, iso: float = 0.0, adaptivity: float = DEFAULT_ADAPTIVITY, *,
                progress=None) -> tuple[np.ndarray, np.ndarray]:
    """The level set ``field == iso`` of ``adf`` as a triangle mesh in the ADF's (mesh/object) space.

    Args:
        adf: the field.
        iso: the level (mesh units); > 0 an outer shell, < 0 an inner one.
        adaptivity: OpenVDB's, in [0, 1].
        progress: optional ``progress(phase, fraction)``; may raise to cancel.

    Returns:
        ``(vertices (V, 3) float64, faces (F, 3) int64)``, outward-oriented
        (normals point to increasing field values).

    Raises:
        ParameterError: a bad option; EmptyMeshError: nothing at that level;
        OpenVDBMissing: no OpenVDB module.
    """
    iso, adaptivity = float(iso), float(adaptivity)
    check_options(adf, iso, adaptivity)
    report = progress or (lambda phase, fraction: None)
    report("band", 0.0)
    band = narrow_band(adf, iso, MESH_HALF_WIDTH)
    report("grid", 0.3)
    vertices, faces = mesh_band(band, adaptivity)
    report("mesh", 1.0)
    if len(faces) == 0:
        raise EmptyMeshError(f"iso {iso:.6g} gives an empty mesh (no voxel of the band crosses it)")
    return vertices, faces


def mesh_band(band: Band, adaptivity: float) -> tuple[np.ndarray, np.ndarray]:
    """Mesh ``band`` at its ``iso``; see :func:`adf_to_mesh` for the returned arrays."""
    index_band = Band(ijk=band.ijk, value=(band.value - np.float32(band.iso)) / np.float32(band.voxel_size),
                      voxel_size=1.0, origin=np.zeros(3), iso=0.0, width=band.width / band.voxel_size)
    grid = band_grid(index_band, background=index_band.width)
    points, triangles, quads = grid.convertToPolygons(0.0, adaptivity)
    faces = triangulate(np.asarray(points, dtype=np.float64), np.asarray(triangles, np.int64),
                        np.asarray(quads, np.int64))
    vertices = band.origin + np.asarray(points, dtype=np.float64) * band.voxel_size
    # volumeToMesh winds its polygons towards decreasing values (into the level set); ours point out.
    return compact(vertices, faces[:, ::-1].copy())


def triangulate(points: np.ndarray, triangles: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """(T + 2Q, 3) int64: triangles, then each quad split along its shorter diagonal."""
    if len(quads) == 0:
        return triangles.reshape(-1, 3)
    a, b, c, d = (quads[:, i] for i in range(4))
    d02 = np.einsum("ij,ij->i", points[a] - points[c], points[a] - points[c])
    d13 = np.einsum("ij,ij->i", points[b] - points[d], points[b] - points[d])
    use02 = d02 <= d13
    first = np.where(use02[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
    second = np.where(use02[:, None], np.stack([a, c, d], 1), np.stack([b, c, d], 1))
    return np.concatenate([triangles.reshape(-1, 3), first, second])


def compact(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop faces that repeat a vertex and vertices no face uses."""
    f = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])]
    used, inverse = np.unique(f.ravel(), return_inverse=True)
    return np.ascontiguousarray(vertices[used]), inverse.reshape(-1, 3).astype(np.int64)
