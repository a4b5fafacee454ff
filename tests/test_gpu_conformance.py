"""The GLSL reconstruction (shaders/lib/adf_query.glsl through gpu_sample) equals the numpy oracle.

100k points per ADF: uniform ones and points on leaf corners, edges and faces
of every level present, where neighbouring leaves of different levels meet and
the field is discontinuous. The CPU evaluates the ADF's dyadic twin (see
:func:`adf_addon.gl.conformance.dyadic_twin`) at the same float32 u points,
so both sides pick the same leaf and only the arithmetic differs.

The ``brick`` layout stores 16-bit samples (``values='u16'``, its default): a
corner then differs from the sample by at most half a quantisation step of its
brick, ``range / 131070`` plus float32 rounding — the bound
``query_model.corner_error_bound`` derives from the pack's own headers. The
distance bound becomes 1e-5 finest cell *plus that bound at the point's leaf*;
``test_brick_quantisation_is_far_below_the_tolerances`` checks that it stays
below 1e-3 finest cell (the tracer's hit tolerance is 0.05 finest cell).
With ``values='float32'`` the plain 1e-5 bound holds unchanged.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from adf_addon.core import BuildParams, Mesh, build, gradient, sample, storage
from adf_addon.core.sampling import leaf_level_at
from adf_addon.gl.conformance import boundary_points, dyadic_twin
from adf_addon.gpu import pack, query_model

pytestmark = pytest.mark.gl
N_POINTS = 100_000


def _torus() -> Mesh:
    tm = trimesh.creation.torus(major_radius=1.0, minor_radius=0.35)
    return Mesh.from_arrays(tm.vertices, tm.faces)


def _sphere() -> Mesh:
    tm = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
    return Mesh.from_arrays(tm.vertices, tm.faces)


CASES = {
    "torus-surface-L6": (_torus, BuildParams(kind="surface", max_level=6), "hash"),
    "torus-surface-L7-grid": (_torus, BuildParams(kind="surface", max_level=7), "grid"),
    "sphere-global-L5": (_sphere, BuildParams(kind="global", max_level=5, error=1e-3), "hash_opt"),
    "sphere-boundary-L7": (_sphere, BuildParams(kind="boundary", max_level=7), "hash"),
    "torus-surface-L7-brick": (_torus, BuildParams(kind="surface", max_level=7), "brick"),
    "sphere-global-L5-brick": (_sphere, BuildParams(kind="global", max_level=5, error=1e-3), "brick"),
    "sphere-boundary-L7-brick-f32": (_sphere, BuildParams(kind="boundary", max_level=7), "brick-float32"),
    # The 32-bit index grid (bigger ADFs, and packs stored before the 16-bit one) on the same ADF.
    "sphere-boundary-L7-brick-grid32": (_sphere, BuildParams(kind="boundary", max_level=7), "brick-u16-32"),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request, ctx):
    from adf_addon.gl.gpu_sample import GPUSampler

    mesh_fn, params, layout = CASES[request.param]
    adf = build(mesh_fn(), params)
    layout, _, values = layout.partition("-")
    values, _, grid_bits = values.partition("-")
    pk = pack(adf, layout=layout, values=values or "u16", brick_grid_bits=int(grid_bits) if grid_bits else None)
    if layout == "brick":
        assert pk.stats["brick_grid_bits"] == (int(grid_bits) if grid_bits else 16)
    sampler = GPUSampler(adf, pack=pk)
    u = boundary_points(adf, N_POINTS, np.random.default_rng(7))
    d_gpu, g_gpu = sampler.sample_u(u)
    twin = dyadic_twin(adf)
    u64 = u.astype(np.float64)
    res = query_model.query(pk, u64, 1)
    return {
        "adf": adf, "sampler": sampler, "u": u, "d_gpu": d_gpu, "g_gpu": g_gpu, "pack": pk,
        "d_cpu": sample(twin, u64), "g_cpu": gradient(twin, u64) / adf.size, "level_cpu": leaf_level_at(twin, u64),
        # 0 except for 16-bit bricks: the format's own bound on a corner's error (see the module doc).
        "q_bound": query_model.corner_error_bound(pk, res.leaf), "cell": adf.size / np.left_shift(1, res.level),
    }


def test_points_cover_every_level(case):
    adf = case["adf"]
    assert len(case["u"]) == N_POINTS
    assert set(np.unique(case["level_cpu"])) == set(np.unique(adf.leaf_level))


def test_distance_matches_cpu_within_1e5_finest_cell(case):
    """1e-5 finest cell, plus the quantisation bound of the point's leaf for 16-bit bricks."""
    adf = case["adf"]
    err = np.abs(case["d_gpu"] - case["d_cpu"])
    excess = err - case["q_bound"]
    assert excess.max() <= 1e-5 * adf.finest_cell, f"max error {err.max() / adf.finest_cell:.3g} cells"
    if not case["q_bound"].any():
        assert err.max() <= 1e-5 * adf.finest_cell


def test_gradient_matches_cpu_relatively(case):
    """1e-5 relative; 16-bit bricks add the bound's effect on corner differences (2 bounds per
    difference, per cell edge, in each of the 3 components)."""
    g_gpu, g_cpu = case["g_gpu"], case["g_cpu"]
    norm = np.maximum(np.linalg.norm(g_cpu, axis=1), 1e-6)
    allowed = 1e-5 * norm + np.sqrt(3) * 2 * case["q_bound"] / case["cell"]
    err = np.linalg.norm(g_gpu - g_cpu, axis=1)
    assert np.all(err <= allowed), f"max relative gradient error {(err / norm).max():.3g}"


def test_brick_quantisation_is_far_below_the_tolerances(case):
    """The derived bound: at most 1e-3 finest cell here (the tracer's hit tolerance is 0.05 finest cell,
    build thresholds are 1e-4 of the mesh or more), and the GPU honours it."""
    if case["pack"].layout != "brick" or case["pack"].textures["adf_bricks"].dtype != np.uint16:
        pytest.skip("float32 corners: no quantisation")
    adf = case["adf"]
    assert case["q_bound"].max() <= 1e-3 * adf.finest_cell
    assert np.abs(case["d_gpu"] - case["d_cpu"]).max() <= 1e-3 * adf.finest_cell


def test_leaf_levels_and_probes(case):
    sampler = case["sampler"]
    assert np.array_equal(sampler.last_levels, case["level_cpu"])
    assert sampler.last_probes.min() >= 1


def test_mesh_space_points_including_outside_the_box(case):
    """The public entry point: mesh coordinates in, float64 out; outside points add their box distance."""
    adf, sampler = case["adf"], case["sampler"]
    rng = np.random.default_rng(3)
    p = adf.origin + adf.size * rng.uniform(-0.5, 1.5, (20_000, 3))
    d, g = sampler.sample(p)
    # Rounding the points to float32 u moves them by up to 6e-8 of the box: the only extra error
    # (besides a 16-bit brick's quantisation bound at the point's leaf).
    u = ((p - adf.origin) / adf.size).astype(np.float32).astype(np.float64)
    res = query_model.query(case["pack"], u, 1)
    q_bound = query_model.corner_error_bound(case["pack"], res.leaf)
    assert np.all(np.abs(d - sample(adf, p)) <= 1e-6 * adf.size + q_bound)
    inside = np.all((p >= adf.origin) & (p <= adf.origin + adf.size), axis=1)
    g_cpu = gradient(adf, p[inside])
    norm = np.maximum(np.linalg.norm(g_cpu, axis=1), 1e-6)
    # Quantised corners move each corner difference by up to 2 bounds (per cell edge, 3 components).
    q_rel = (np.sqrt(3) * 2 * q_bound / (adf.size / np.left_shift(1, res.level)))[inside] / norm
    rel = np.linalg.norm(g[inside] - g_cpu, axis=1) / norm
    assert np.percentile(rel - q_rel, 99.9) <= 1e-4


def test_level8_is_within_float32_resolution(ctx):
    """At level 8, 1e-5 of a finest cell (1.2e-7 here) is below float32 resolution of |d| up to 1.5.

    The bound becomes: 1e-5 finest cell or 2 ulp of the distance, whichever is larger.
    """
    from adf_addon.gl.gpu_sample import GPUSampler

    adf = build(_torus(), BuildParams(kind="surface", max_level=8))
    u = boundary_points(adf, N_POINTS, np.random.default_rng(11))
    d_gpu, _ = GPUSampler(adf).sample_u(u)
    d_cpu = sample(dyadic_twin(adf), u.astype(np.float64))
    bound = np.maximum(1e-5 * adf.finest_cell, 2 * np.spacing(np.abs(d_cpu).astype(np.float32)))
    assert np.all(np.abs(d_gpu - d_cpu) <= bound)
    near = np.abs(d_cpu) < 0.1  # near the surface the plain bound holds
    assert np.abs(d_gpu - d_cpu)[near].max() <= 1e-5 * adf.finest_cell


def test_cli_sample_gpu(ctx, tmp_path):
    from adf_addon.cli.main import main
    from adf_addon.gl.gpu_sample import gpu_sample

    adf = build(_sphere(), BuildParams(kind="surface", max_level=5))
    storage.save(adf, tmp_path / "a.npz")
    pts = np.random.default_rng(0).normal(size=(500, 3))
    np.save(tmp_path / "p.npy", pts)
    argv = ["sample", str(tmp_path / "a.npz"), str(tmp_path / "p.npy"), "-o", str(tmp_path / "d.npy"), "--gpu"]
    assert main(argv) == 0
    d = np.load(tmp_path / "d.npy")
    assert d.shape == (500,) and np.array_equal(d, gpu_sample(adf, pts)[0])
    assert np.abs(d - sample(adf, pts)).max() <= 1e-6 * adf.size
