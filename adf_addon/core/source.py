"""What an ADF was built from, kept for incremental rebuilds (:mod:`.rebuild`).

A rebuild needs the previous mesh (to see which triangles an edit changed) and the previous samples as
the builder computed them, in float64 (the stored samples are float32; a reused value must be exactly
the one a full build would compute, or a cell's verdict could differ at the threshold). Neither is part
of the ADF proper: a build keeps them only when asked (``build(..., keep_source=True)``, the CLI's
``--keep-source``), a rebuild always does (so edits chain), and a saved file holds them as four optional
arrays (:mod:`.storage`). With them go the samples' sign margins (how far the winding number is certified
from 1/2), which tell a rebuild where a sign cannot be moved by libigl's approximation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import StorageError
from .mesh import Mesh


@dataclass(frozen=True, eq=False)
class BuildSource:
    """The mesh an ADF was built from and its samples in float64.

    Attributes:
        mesh: the validated :class:`.mesh.Mesh` given to the build.
        exact_samples: (S,) float64, the field at each sample of the ADF (``float32`` of it is the stored sample).
        margins: (S,) float32, each sample's certified sign margin (a lower bound of |w − 1/2|, negative
            inside, 0: none; :meth:`.distance.SignedDistance.signed_and_margin`): a rebuild reuses a sample's
            sign near a hole only where the margin shows libigl's approximation cannot move it across 1/2.
    """

    mesh: Mesh
    exact_samples: np.ndarray
    margins: np.ndarray

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays a saved file holds (``source_vertices`` (V, 3) float64, ``source_faces`` (F, 3) int64,
        ``source_exact`` (S,) float64)."""
        return {
            "source_vertices": np.ascontiguousarray(self.mesh.vertices, dtype=np.float64),
            "source_faces": np.ascontiguousarray(self.mesh.faces, dtype=np.int64),
            "source_exact": np.ascontiguousarray(self.exact_samples, dtype=np.float64),
            "source_margin": np.ascontiguousarray(self.margins, dtype=np.float32),
        }

    @classmethod
    def from_arrays(cls, vertices: np.ndarray, faces: np.ndarray, exact: np.ndarray, margins: np.ndarray,
                    samples: np.ndarray):
        """Check and wrap the four saved arrays; ``samples`` (S,) float32 the ADF's stored samples."""
        if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3 or not len(faces):
            raise StorageError("source_vertices and source_faces must be (V, 3) and (F, 3) arrays")
        if faces.min() < 0 or faces.max() >= len(vertices) or not np.all(np.isfinite(vertices)):
            raise StorageError("source_faces index outside source_vertices, or a vertex is not finite")
        if exact.shape != samples.shape or not np.array_equal(exact.astype(np.float32), samples):
            raise StorageError("source_exact does not round to the stored samples: it belongs to another ADF")
        if margins.shape != samples.shape or not np.all(np.isfinite(margins)):
            raise StorageError("source_margin must hold one finite margin per sample")
        return cls(Mesh(np.ascontiguousarray(vertices), np.ascontiguousarray(faces)), np.ascontiguousarray(exact),
                   np.ascontiguousarray(margins))
