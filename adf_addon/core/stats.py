"""What an ADF costs and how accurate it is.

``measure_error`` compares the reconstruction with the exact signed distance
at *fresh* random points (never the builder's test points), in the whole cube
and in a narrow band within two finest cells of the surface. ``summary``
gathers counts, bytes and timings into the JSON-able dict that the CLI and the
Blender panel show.
"""

from __future__ import annotations

import numpy as np

from .adf import ADF
from .crossing import leaf_crossing
from .distance import SignedDistance
from .sampling import locate, sample
from .sheets import field_of
from .threshold import capped_leaves
from .tolerance import tol


def _errors(e: np.ndarray) -> dict:
    a = np.abs(e)
    if len(a) == 0:
        return {"points": 0, "max": None, "rms": None, "p99": None}
    return {
        "points": int(len(a)),
        "max": float(a.max()),
        "rms": float(np.sqrt(np.mean(a * a))),
        "p99": float(np.percentile(a, 99)),
    }


def band_points(distance: SignedDistance, width: float, n: int, rng: np.random.Generator) -> np.ndarray:
    """(M, 3) float64 random points within ``width`` of the mesh surface (M <= n).

    Area-weighted points on the triangles, jittered uniformly in a cube of
    half-side ``width``, kept where the exact |d| <= width.
    """
    mesh = distance.mesh
    area = mesh.face_areas
    tri = mesh.faces[rng.choice(len(mesh.faces), size=n, p=area / area.sum())]  # only n triangles gathered
    a, b, c = (mesh.vertices[tri[:, k]] for k in range(3))
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    pts = (1 - s)[:, None] * a + (s * (1 - r2))[:, None] * b + (s * r2)[:, None] * c
    pts += rng.uniform(-width, width, size=(n, 3))
    return pts


def near_surface_samples(field, width: float, n: int, rng: np.random.Generator, origin=None,
                         size: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(points (k, 3), exact (k,))``: :func:`band_points` of ``n`` draws kept inside the cube ``origin``,
    ``size`` (when given) and where ``field``'s exact |value| is within ``width``: the band every error of the
    project is measured in (this module's ``band``, a view's projected error, the peers' grids)."""
    pts = band_points(field, width, n, rng)
    if origin is not None:
        pts = pts[np.all((pts >= origin) & (pts <= origin + size), axis=1)]
    exact = field.signed(pts)
    keep = np.abs(exact) <= width
    return pts[keep], exact[keep]


def measure_error(adf: ADF, distance: SignedDistance, n_points: int = tol.error_points, seed: int = 0) -> dict:
    """Reconstruction error at fresh random points.

    Returns a dict with ``box`` and ``band`` entries (``points``, ``max``,
    ``rms``, ``p99`` of |sample - exact| in mesh units) and, for surface ADFs,
    ``relative_max``: the largest |error| / |d| at box points in leaves that
    do not cross the surface and are coarser than ``max_level`` (where the
    seed's rule bounds it by ``surface_tolerance``), and
    ``relative_max_at_max_level``: the same in non-crossing leaves of
    ``max_level``, which the rule may have wanted split (the build's
    ``info["surface_stopped_by_max_level"]`` counts them).
    """
    distance = field_of(adf, distance)  # the field the ADF sampled: with its sheets' shell, if any
    rng = np.random.default_rng(seed)
    box = adf.origin + rng.random((n_points, 3)) * adf.size
    exact_box = distance.signed(box)
    err_box = sample(adf, box) - exact_box
    width = 2.0 * adf.finest_cell
    band, exact_band = near_surface_samples(distance, width, n_points, rng, adf.origin, adf.size)
    err_band = sample(adf, band) - exact_band
    out = {"box": _errors(err_box), "band": _errors(err_band), "seed": seed}
    if adf.kind == "surface":
        leaf, _, _ = locate(adf, box)
        off_surface = ~leaf_crossing(adf)[leaf]
        rel = np.abs(err_box) / np.maximum(np.abs(exact_box), 1e-300)
        # The seed's rule bounds the error where it decides; leaves of max_level
        # that the rule wanted split could not be, so they are reported apart.
        deepest = capped_leaves(adf)[leaf]  # the max level, or the position's own ceiling
        ruled, stopped = rel[off_surface & ~deepest], rel[off_surface & deepest]
        out["relative_max"] = float(ruled.max()) if len(ruled) else None
        out["relative_max_at_max_level"] = float(stopped.max()) if len(stopped) else None
    return out


def dense_grid_bytes(max_level: int) -> int:
    """Bytes of a dense float32 grid with the ADF's finest resolution ((2^L + 1)^3 samples)."""
    return 4 * ((1 << max_level) + 1) ** 3


def summary(adf: ADF) -> dict:
    """Counts, bytes, timings and (if measured) errors of ``adf`` as a JSON-able dict."""
    stored = adf.bytes_stored()
    dense = dense_grid_bytes(adf.max_level)
    info = adf.info
    error = info.get("error") or {}
    box = error.get("box") or {}
    return {
        "kind": adf.kind,
        "max_level": adf.max_level,
        "level_reached": int(adf.leaf_level.max()),
        "domain": {"origin": adf.origin.tolist(), "size": adf.size, "finest_cell": adf.finest_cell},
        "cells": int(sum(adf.cells_per_level())),
        "cells_per_level": adf.cells_per_level(),
        "leaves": adf.leaf_count,
        "leaves_per_level": adf.leaves_per_level(),
        "samples": adf.sample_count,
        "bytes": stored,
        "bytes_total": stored["total"],
        "bytes_resident": resident_bytes(adf),
        "dense_grid_bytes": dense,
        "fraction_of_dense": stored["total"] / dense,
        "build_seconds": (info.get("seconds") or {}).get("total"),
        "seconds": info.get("seconds"),
        "threshold": info.get("threshold"),
        "budget_limited": info.get("budget_limited"),
        "exact_queries": info.get("exact_queries"),
        "max_error": box.get("max"),
        "rms_error": box.get("rms"),
        "error": error or None,
        "plan": info.get("plan"),
        "warnings": info.get("warnings") or [],
        "surface_stopped_by_max_level": info.get("surface_stopped_by_max_level"),
        "crack_free": info.get("crack_free"),
        # The stored sheet leaves (core/sheets.py) are the authority on how many leaves hold a shell.
        "sheets": (_sheet_stats(info["sheets"], adf.sheet_count, adf.rim_count) if info.get("sheets")
                   else info.get("sheets")),
        "threshold_unmet": info.get("threshold_unmet"),
        "rebuild": info.get("rebuild"),  # an incremental rebuild's facts (core/rebuild.py), None for a build
        "params": adf.params,
    }


def resident_bytes(adf: ADF) -> int:
    """Bytes of a queryable ADF in memory: stored arrays plus derived index arrays."""
    n, s = adf.leaf_count, adf.sample_count
    # leaf_level 1 + leaf_start 8 + span 8 + leaf_coord 24 + leaf_corner 32; per sample value 4 + key 8
    return 73 * n + 12 * s + 32


def _sheet_stats(summary: dict, sheet_leaves: int, rim_leaves: int) -> dict:
    """The build's sheet summary for the stats: counts and parts, without the rebuild's list of face indices."""
    out = {k: v for k, v in summary.items() if k != "face_list"}
    out["sheet_leaves"] = sheet_leaves
    out["rim_leaves"] = rim_leaves
    return out
