"""Bake a field into a new adaptive ADF, with the same kinds, levels and threshold promise as a mesh build.

The core builder (:func:`adf_addon.core.build.build`) samples any oracle with
the :class:`~adf_addon.core.distance.SignedDistance` protocol; here that is
:class:`FieldOracle`, which evaluates the combined field (no winding number:
its signs are the field's, so nothing is inherited). The domain is the cube
around the field's bounds, padded as for a mesh; cells the surface left
(a difference carved them away, an intersection never held them) stay
coarse, because the builder only refines crossing cells. The result is then
checked against the field itself at fresh points within two finest cells of
its surface: ``info["error_vs_field"]`` (max, p99, points), what the CLI's
``--json`` reports.
"""

from __future__ import annotations

import time

import numpy as np

from ..core.build import build
from ..core.errors import ParameterError
from ..core.mesh import Mesh
from ..core.params import BuildParams
from ..core.sampling import sample
from .field import Field, points_array

#: Fresh points of the error check (the operations issue measures at 20,000).
ERROR_POINTS = 20_000


class FieldOracle:
    """A :class:`.field.Field` with the builder's oracle protocol (values; certificates all 0)."""

    sign_inheritance = False
    winding_bound = None

    def __init__(self, field: Field, domain_mesh: Mesh):
        self.field = field
        self.mesh = domain_mesh
        self.queries = 0
        self.winding_queries = 0
        self.seconds = {"unsigned": 0.0, "winding": 0.0}
        self.init_seconds = 0.0

    def signed(self, points, progress=None) -> np.ndarray:
        return self.signed_and_margin(points, progress=progress)[0]

    def signed_and_margin(self, points, inherited=None, progress=None):
        p = points_array(points)
        t0 = time.perf_counter()
        d = np.asarray(self.field.signed(p), dtype=np.float64)
        self.seconds["unsigned"] += time.perf_counter() - t0
        self.queries += len(p)
        if progress is not None:
            progress(len(p), len(p))
        return d, np.zeros(len(p), dtype=np.float32)


def box_mesh(lo: np.ndarray, hi: np.ndarray) -> Mesh:
    """The closed box ``[lo, hi]`` as 12 triangles: the builder takes its domain (and stats) from it."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    hi = np.maximum(hi, lo + 1e-9 * max(1.0, float(np.abs(lo).max())))  # a flat box still has a cube
    v = np.array([[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1]) for x in (lo[0], hi[0])])
    f = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                  [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])
    return Mesh.from_arrays(v, f)


def band_samples(adf, field: Field, n_points: int = ERROR_POINTS, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``(points (k, 3), field values (k,))``: fresh random points within two finest cells of the ADF's surface.

    Points are drawn uniformly inside random leaves that can hold the surface (crossing leaves: the
    surface lies in them), kept where the field's |value| is within two finest cells; up to a few
    rounds until ``n_points`` are found. :func:`error_vs_field` measures the ADF there; a peer's grid can
    be measured at the very same points.
    """
    from ..core.crossing import crossing_boxes

    rng = np.random.default_rng(seed)
    width = 2.0 * adf.finest_cell
    lo, edge = crossing_boxes(adf)
    if not len(edge):
        return np.zeros((0, 3)), np.zeros(0)
    found, values = [], []
    for _ in range(8):
        pick = rng.integers(0, len(edge), size=2 * n_points)
        p = lo[pick] + rng.random((len(pick), 3)) * edge[pick, None]
        f = field.signed(p)
        keep = np.abs(f) <= width
        found.append(p[keep])
        values.append(f[keep])
        if sum(len(x) for x in found) >= n_points:
            break
    return np.concatenate(found)[:n_points], np.concatenate(values)[:n_points]


def error_vs_field(adf, field: Field, n_points: int = ERROR_POINTS, seed: int = 0) -> dict:
    """Max, p99 and rms of |ADF - field| at :func:`band_samples` (two finest cells of the ADF's surface)."""
    width = 2.0 * adf.finest_cell
    p, f = band_samples(adf, field, n_points, seed)
    if not len(p):
        return {"points": 0, "max": None, "p99": None, "rms": None}
    err = np.abs(sample(adf, p) - f)
    return {"points": int(len(p)), "max": float(err.max()) if len(err) else None,
            "p99": float(np.percentile(err, 99)) if len(err) else None,
            "rms": float(np.sqrt(np.mean(err**2))) if len(err) else None, "width": float(width)}


def bake(field: Field, max_level: int = 8, error: float | None = None, kind: str = "surface",
         max_memory_mb: float | None = None, progress=None, check_points: int = ERROR_POINTS):
    """A new ADF of ``field``: the builder's levels, threshold and surface rule, checked against ``field``.

    Args:
        field: what to bake (:func:`.combine`, :func:`.offset`, :func:`.shell`, :func:`.morph`, an :class:`.Operand`).
        max_level, error, kind, max_memory_mb: as for a mesh build (:class:`~adf_addon.core.params.BuildParams`;
            ``error`` None: the builder's default relative threshold).
        progress: ``progress(phase, fraction)``; may raise to cancel (nothing is returned then).
        check_points: fresh points of :func:`error_vs_field` (0: skip the check).

    Returns:
        The ADF; ``info["bake"]`` records the field (its description) and ``info["error_vs_field"]`` the check.
    """
    if not isinstance(field, Field):
        raise ParameterError(f"bake needs a field, got {type(field).__name__}")
    lo, hi = (np.asarray(x, dtype=np.float64) for x in field.bounds())
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ParameterError("the field's bounds are not finite")
    kwargs = {"kind": kind, "max_level": max_level, "thickness": 0.0}  # operands' shells are in their samples
    if error is not None:
        kwargs["error"] = error
    if max_memory_mb is not None:
        kwargs["max_memory_mb"] = max_memory_mb
    params = BuildParams(**kwargs)
    domain = box_mesh(lo, hi)
    oracle = FieldOracle(field, domain)
    t0 = time.perf_counter()
    adf = build(domain, params, progress=progress, distance=oracle)
    seconds = time.perf_counter() - t0
    adf.info["mesh"] = None  # no mesh: the field's description says what was baked
    adf.info["bake"] = {"field": field.description(), "seconds": seconds, "field_queries": oracle.queries}
    if check_points:
        adf.info["error_vs_field"] = error_vs_field(adf, field, check_points)
    return adf
