"""Benchmark peer: a dense uniform float32 grid of the ADF's finest resolution.

The grid holds the exact signed distance (the same libigl oracle as the ADF
builder) at all (2^L + 1)^3 lattice points of the ADF's cube and
reconstructs trilinearly, like a level-L leaf. It is what an ADF of level L
is compared with when one asks "why not just a 3D texture?".

Tracing uses *the same tracer*: the renderer has no dense-grid mode, so
:func:`shader_search_path` writes a drop-in ``lib/adf_query.glsl`` (same
function names and signatures, :data:`DENSE_QUERY_GLSL`) into a temporary
folder that is searched before the repository's ``shaders/``; the trace
program's ``trace.frag.glsl`` then marches the dense grid unchanged. The grid
is uploaded as the ``adf_grid`` sampler (already a ``sampler3D`` in the
library interface), one R32F texel per lattice point; the eight corners are
fetched with ``texelFetch`` and blended by the same ``lib/trilinear.glsl`` as
the ADF leaves, so the numbers differ from an ADF only by the lookup.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: Drop-in replacement of shaders/lib/adf_query.glsl for a dense grid in ``adf_grid``.
DENSE_QUERY_GLSL = """
// Dense-grid stand-in for adf_query.glsl (benchmarks/tradeoff/dense.py).
// adf_grid: (2^L + 1)^3 texels, R = signed distance at lattice point (x, y, z).
ivec3 adf_fine_cell(vec3 u)
{
    int n = 1 << adf_max_level;
    return min(ivec3(floor(clamp(u, 0.0, 1.0) * float(n))), ivec3(n - 1));
}

void adf_dense_corners(ivec3 c, out vec4 lo, out vec4 hi)
{
    lo = vec4(texelFetch(adf_grid, c, 0).r, texelFetch(adf_grid, c + ivec3(1, 0, 0), 0).r,
              texelFetch(adf_grid, c + ivec3(0, 1, 0), 0).r, texelFetch(adf_grid, c + ivec3(1, 1, 0), 0).r);
    hi = vec4(texelFetch(adf_grid, c + ivec3(0, 0, 1), 0).r, texelFetch(adf_grid, c + ivec3(1, 0, 1), 0).r,
              texelFetch(adf_grid, c + ivec3(0, 1, 1), 0).r, texelFetch(adf_grid, c + ivec3(1, 1, 1), 0).r);
}

// The tracer's leaf interface: every "leaf" is a finest cell, its index the cell's x + n (y + n z).
int adf_query(vec3 u, inout int level, inout int probes)
{
    ivec3 c = adf_fine_cell(u);
    int n = 1 << adf_max_level;
    level = adf_max_level;
    return c.x + n * (c.y + n * c.z);
}

vec3 adf_local(vec3 u, int leaf_level)
{
    return clamp(clamp(u, 0.0, 1.0) * float(1 << adf_max_level) - vec3(adf_fine_cell(u)), 0.0, 1.0);
}

void adf_corners(int leaf, out vec4 lo, out vec4 hi)
{
    int n = 1 << adf_max_level;
    adf_dense_corners(ivec3(leaf % n, (leaf / n) % n, leaf / (n * n)), lo, hi);
}

// The tracer's step: the cell and its corners at once, as adf_query.glsl's adf_leaf_at.
int adf_leaf_at(vec3 u, inout int level, inout int probes, out vec4 lo, out vec4 hi)
{
    ivec3 c = adf_fine_cell(u);
    int n = 1 << adf_max_level;
    level = adf_max_level;
    adf_dense_corners(c, lo, hi);
    return c.x + n * (c.y + n * c.z);
}

float adf_distance(vec3 u, inout int level, out int leaf_level, inout int probes)
{
    ivec3 c = adf_fine_cell(u);
    vec3 t = clamp(clamp(u, 0.0, 1.0) * float(1 << adf_max_level) - vec3(c), 0.0, 1.0);
    level = adf_max_level;
    leaf_level = adf_max_level;
    vec4 lo, hi;
    adf_dense_corners(c, lo, hi);
    return trilinear(lo, hi, t) + length(u - clamp(u, 0.0, 1.0)) * adf_size;
}

vec3 adf_gradient(vec3 u, inout int level, inout int probes)
{
    ivec3 c = adf_fine_cell(u);
    vec3 t = clamp(clamp(u, 0.0, 1.0) * float(1 << adf_max_level) - vec3(c), 0.0, 1.0);
    vec4 lo, hi;
    adf_dense_corners(c, lo, hi);
    return trilinear_gradient(lo, hi, t) * (float(1 << adf_max_level) / adf_size);
}

vec3 adf_smooth_normal(vec3 u, inout int level, inout int probes)
{
    vec3 g = adf_gradient(u, level, probes);
    return dot(g, g) > 0.0 ? normalize(g) : vec3(0.0, 0.0, 1.0);
}

vec3 adf_normal(vec3 u, bool smooth_normal, inout int level, inout int probes)
{
    vec3 g = adf_gradient(u, level, probes);
    return smooth_normal ? (dot(g, g) > 0.0 ? normalize(g) : vec3(0.0, 0.0, 1.0)) : g;
}
"""


@dataclass
class DenseGrid:
    """Exact signed distance on the (2^L + 1)^3 lattice of a cube.

    Attributes:
        origin, size, max_level: the cube (the ADF's domain) and L.
        values: (n + 1, n + 1, n + 1) float32 indexed [z, y, x] (the 3D texel order), n = 2^L.
        seconds: wall time of the exact queries.
    """

    origin: np.ndarray
    size: float
    max_level: int
    values: np.ndarray
    seconds: float = 0.0
    kind: str = "dense"  # not "surface": the tracer steps 1.0 x d, as for global/boundary ADFs

    @property
    def finest_cell(self) -> float:
        return self.size / (1 << self.max_level)

    @property
    def nbytes(self) -> int:
        return int(self.values.nbytes)

    def _locate(self, points: np.ndarray):
        n = 1 << self.max_level
        u = (np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.origin) / self.finest_cell
        uc = np.clip(u, 0.0, float(n))
        outside = np.linalg.norm(u - uc, axis=1) * self.finest_cell
        c = np.minimum(np.floor(uc).astype(np.int64), n - 1)
        return c, uc - c, outside

    def _corners(self, c: np.ndarray) -> np.ndarray:
        """(M, 2, 2, 2) float64 corner values indexed [dz, dy, dx]."""
        v = self.values
        out = np.empty((len(c), 2, 2, 2))
        for dz in (0, 1):
            for dy in (0, 1):
                for dx in (0, 1):
                    out[:, dz, dy, dx] = v[c[:, 2] + dz, c[:, 1] + dy, c[:, 0] + dx]
        return out

    def sample(self, points: np.ndarray) -> np.ndarray:
        """(M,) trilinear reconstruction (distance to the cube added outside, as the ADF does)."""
        c, t, outside = self._locate(points)
        v = self._corners(c)
        z = v[:, 0] * (1 - t[:, 2, None, None]) + v[:, 1] * t[:, 2, None, None]
        y = z[:, 0] * (1 - t[:, 1, None]) + z[:, 1] * t[:, 1, None]
        return y[:, 0] * (1 - t[:, 0]) + y[:, 1] * t[:, 0] + outside

    def gradient(self, points: np.ndarray) -> np.ndarray:
        """(M, 3) gradient of the trilinear interpolant, mesh units."""
        c, t, _ = self._locate(points)
        v = self._corners(c)
        tx, ty, tz = t[:, 0], t[:, 1], t[:, 2]

        def lerp(a, b, s):
            return a * (1 - s) + b * s

        gx = lerp(lerp(v[:, 0, 0, 1] - v[:, 0, 0, 0], v[:, 0, 1, 1] - v[:, 0, 1, 0], ty),
                  lerp(v[:, 1, 0, 1] - v[:, 1, 0, 0], v[:, 1, 1, 1] - v[:, 1, 1, 0], ty), tz)
        gy = lerp(lerp(v[:, 0, 1, 0] - v[:, 0, 0, 0], v[:, 0, 1, 1] - v[:, 0, 0, 1], tx),
                  lerp(v[:, 1, 1, 0] - v[:, 1, 0, 0], v[:, 1, 1, 1] - v[:, 1, 0, 1], tx), tz)
        gz = lerp(lerp(v[:, 1, 0, 0] - v[:, 0, 0, 0], v[:, 1, 0, 1] - v[:, 0, 0, 1], tx),
                  lerp(v[:, 1, 1, 0] - v[:, 0, 1, 0], v[:, 1, 1, 1] - v[:, 0, 1, 1], tx), ty)
        return np.stack([gx, gy, gz], axis=1) / self.finest_cell

    def gpu_pack(self):
        """A stand-in for ``GPUPack``: the grid as ``adf_grid``, 1-texel dummies for the other samplers."""
        from adf_addon.gpu.pack import PLACEHOLDER_UNIFORMS, placeholder_textures

        textures = {**placeholder_textures(), "adf_grid": self.values[..., None]}
        uniforms = {**PLACEHOLDER_UNIFORMS, "adf_max_level": self.max_level, "adf_grid_level": self.max_level}
        # Its rays start at its own surface's box, as an ADF pack's do (a fair peer for the tracer's frame times).
        bounds = lattice_table(self.values, self.finest_cell, self.size)
        return _Pack(textures, uniforms, {"adf_grid": self.nbytes, "total": self.nbytes}, "dense", bounds)


def lattice_table(values: np.ndarray, finest: float, size: float) -> list[list[float]]:
    """``adf_addon.gpu.trace_bounds.table``'s rows for a dense lattice of samples (values (n, n, n) float32,
    [z, y, x], spacing ``finest``).

    Conservative by one cell: a cell's field is <= t only where a corner is, so the box of the lattice
    points <= t, widened by one cell on each side, holds the set. (The render benchmarks' dense-grid peer:
    its rays start at its own surface's box, as the ADF's do.)
    """
    rows = []
    n = values.shape[0]
    from adf_addon.gpu.trace_bounds import THRESHOLD_CELLS

    for s in THRESHOLD_CELLS:
        t = s * finest
        below = values <= t
        lo, hi = np.full(3, 1.0), np.zeros(3)
        if below.any():
            for axis, reduce_over in ((0, (0, 1)), (1, (0, 2)), (2, (1, 2))):  # x, y, z of a [z, y, x] array
                hit = np.flatnonzero(below.any(axis=reduce_over))
                lo[axis] = max(0.0, (hit[0] - 1) / (n - 1))
                hi[axis] = min(1.0, (hit[-1] + 1) / (n - 1))
        rows.append([float(t), *map(float, lo), *map(float, hi)])
    return rows


@dataclass
class _Pack:
    textures: dict
    uniforms: dict
    bytes: dict
    layout: str
    trace_bounds: list | None = None


def compute(distance, origin, size: float, level: int, chunk: int = 1 << 20) -> DenseGrid:
    """Exact signed distance at every lattice point, queried in chunks of ``chunk`` points (bounded memory)."""
    n = (1 << level) + 1
    step = size / (1 << level)
    values = np.empty(n**3, dtype=np.float32)
    axis = np.arange(n, dtype=np.float64) * step
    t0 = time.perf_counter()
    for start in range(0, n**3, chunk):
        idx = np.arange(start, min(start + chunk, n**3))
        # Flat index = x + n (y + n z): [z, y, x] order after the reshape below.
        x, y, z = idx % n, (idx // n) % n, idx // (n * n)
        pts = np.asarray(origin, dtype=np.float64) + np.stack([axis[x], axis[y], axis[z]], axis=1)
        values[idx] = distance.signed(pts)
    seconds = time.perf_counter() - t0
    return DenseGrid(np.asarray(origin, dtype=np.float64), float(size), level, values.reshape(n, n, n), seconds)


def _errors(e: np.ndarray) -> dict:
    """max / rms / p99 of |e| (the keys of ``core.stats.measure_error``)."""
    a = np.abs(e)
    if len(a) == 0:
        return {"points": 0, "max": None, "rms": None, "p99": None}
    return {"points": int(len(a)), "max": float(a.max()), "rms": float(np.sqrt(np.mean(a * a))),
            "p99": float(np.percentile(a, 99))}


def measure_error(grid: DenseGrid, distance, n_points: int, seed: int = 0) -> dict:
    """Box and band errors at fresh random points, drawn exactly as ``core.stats.measure_error`` draws them."""
    from adf_addon.core.stats import band_points

    rng = np.random.default_rng(seed)
    box = grid.origin + rng.random((n_points, 3)) * grid.size
    err_box = grid.sample(box) - distance.signed(box)
    width = 2.0 * grid.finest_cell
    band = band_points(distance, width, n_points, rng)
    band = band[np.all((band >= grid.origin) & (band <= grid.origin + grid.size), axis=1)]
    exact = distance.signed(band)
    inside = np.abs(exact) <= width
    err_band = grid.sample(band[inside]) - exact[inside]
    return {"box": _errors(err_box), "band": _errors(err_band), "seed": seed}


def shader_search_path() -> list[Path]:
    """Shader search path whose ``lib/adf_query.glsl`` is the dense-grid query (a fresh temporary folder)."""
    from adf_addon.shading.interface import default_search_path

    folder = Path(tempfile.mkdtemp(prefix="adf-dense-shaders-"))
    (folder / "lib").mkdir()
    (folder / "lib" / "adf_query.glsl").write_text(DENSE_QUERY_GLSL, encoding="utf-8")
    return [folder, *default_search_path()]
