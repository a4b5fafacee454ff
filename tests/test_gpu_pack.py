"""GPU representation: packing, the numpy model of the GLSL QUERY, probe counts, normal texture."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import trimesh

from adf_addon.core import ADF, BuildParams, Mesh, build, lattice
from adf_addon.core.sampling import gradient, locate, sample
from adf_addon.gpu import (
    LAYOUTS,
    TEXTURE_NAMES,
    UNIFORM_NAMES,
    TextureLimitError,
    pack,
    query,
    query_model,
    smooth_normal,
)
from adf_addon.gpu import normals as gpu_normals
from adf_addon.gpu.cells import all_cells
from adf_addon.gpu.hash_table import cell_hash, key_pair
from adf_addon.gpu.rays import camera_rays, trace
from adf_addon.gpu.texture_layout import MAX_2D_SIDE, MAX_3D_SIDE, MAX_EXACT_INT, wrap_rows

LIB = Path(__file__).resolve().parents[1] / "shaders" / "lib"
N_POINTS = 100_000


def _unit(adf: ADF) -> ADF:
    """The same octree on [0, 1]^3: normalised points are then exact mesh points for ``locate``."""
    return ADF(origin=np.zeros(3), size=1.0, max_level=adf.max_level, kind=adf.kind,
               leaf_level=adf.leaf_level, sample_value=adf.sample_value)


def _build(mesh: trimesh.Trimesh, kind: str, level: int, error: float = 1e-3) -> ADF:
    return build(Mesh.from_arrays(mesh.vertices, mesh.faces), BuildParams(kind=kind, max_level=level, error=error))


@pytest.fixture(scope="module")
def torus() -> ADF:
    return _build(trimesh.creation.torus(1.0, 0.3), "surface", 6)


@pytest.fixture(scope="module")
def adfs(torus) -> dict[str, ADF]:
    """Unit-domain ADFs with different level profiles (surface, boundary: very coarse leaves, global box)."""
    return {
        "torus-surface-6": _unit(torus),
        "sphere-boundary-7": _unit(_build(trimesh.creation.icosphere(2), "boundary", 7)),
        "box-global-5": _unit(_build(trimesh.creation.box(), "global", 5)),
    }


@pytest.fixture(scope="module")
def packs(adfs) -> dict[tuple[str, str], object]:
    return {(name, layout): pack(adf, layout=layout) for name, adf in adfs.items() for layout in LAYOUTS}


def _assert_same_leaf(adf: ADF, pk, res, expected: np.ndarray) -> None:
    """``res`` names the leaves ``expected`` (indices from ``locate``).

    The hash and grid layouts return leaf indices. The brick layout returns handles (a coarse
    leaf's index among the coarse leaves, or a brick position): there the level must match, which
    with the point fixes the cell, and the handle's corners must be the leaf's corners within the
    quantisation bound the format guarantees (:func:`query_model.corner_error_bound`).
    """
    if pk.layout != "brick":
        np.testing.assert_array_equal(res.leaf, expected)
    np.testing.assert_array_equal(res.level, adf.leaf_level[expected])
    got = query_model.corner_values(pk, res.leaf).astype(np.float64)
    want = adf.leaf_corner_values()[expected].astype(np.float64)
    bound = query_model.corner_error_bound(pk, res.leaf)
    assert np.all(np.abs(got - want) <= bound[:, None])


def _face_points(adf: ADF, rng: np.random.Generator, count: int) -> np.ndarray:
    """(count, 3) points on cell faces, edges and corners of every level, box faces u = 0 and 1 included."""
    level = rng.integers(0, adf.max_level + 1, count)
    grid = rng.integers(0, (1 << level)[:, None] + 1, (count, 3)) / (1 << level)[:, None]
    on_lattice = rng.random((count, 3)) < rng.choice([1 / 3, 2 / 3, 1.0], count)[:, None]  # face/edge/corner
    return np.where(on_lattice, grid, rng.random((count, 3)))


# ----------------------------------------------------------------- the query
@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("name", ["torus-surface-6", "sphere-boundary-7", "box-global-5"])
def test_query_finds_the_leaf_of_locate(adfs, packs, name, layout):
    adf, pk = adfs[name], packs[(name, layout)]
    rng = np.random.default_rng(1)
    random = rng.random((N_POINTS // 2, 3)).astype(np.float32).astype(np.float64)
    faces = _face_points(adf, rng, N_POINTS // 2)
    u = np.concatenate([random, faces, np.eye(3), 1 - np.eye(3), [[0, 0, 0], [1, 1, 1]]])
    expected = locate(adf, u)[0]
    # The answer must not depend on where the walk resumes.
    for start in (1, rng.integers(0, adf.max_level + 1, len(u))):
        _assert_same_leaf(adf, pk, query(pk, u, start), expected)


@pytest.mark.parametrize("layout", LAYOUTS)
def test_distance_and_gradient_match_the_cpu_oracle(adfs, packs, layout):
    adf, pk = adfs["torus-surface-6"], packs[("torus-surface-6", layout)]
    # float32 points (what the GPU receives); some outside the cube.
    u = np.random.default_rng(2).uniform(-0.1, 1.1, (20_000, 3)).astype(np.float32).astype(np.float64)
    d, res = query_model.distance(pk, u, 1, adf.size)
    # The brick layout's 16-bit samples err by at most their quantisation bound (0 for float32 corners).
    bound = query_model.corner_error_bound(pk, res.leaf)
    assert np.all(np.abs(d - sample(adf, u)) <= bound + 1e-9 * adf.finest_cell)
    g, _ = query_model.gradient(pk, u, 1, adf.size)
    # d/dt of the trilinear blend mixes corner differences: each errs by at most 2 bounds, per cell edge.
    cell = adf.size / np.left_shift(1, res.level)
    assert np.all(np.abs(g - gradient(adf, u)) <= (2 * bound / cell + 1e-9)[:, None])


def test_probe_counts(capsys):
    """Probes per query at random points (fresh queries from level 1) and along sphere-traced rays.

    Level 7, so the grid layout (G = 6) still needs its hash for the finest leaves.
    """
    torus = _build(trimesh.creation.torus(1.0, 0.3), "surface", 7)
    origins, dirs = camera_rays(1500, seed=3)
    u = np.random.default_rng(4).random((N_POINTS // 4, 3))
    measured = {}
    for layout in LAYOUTS:
        pk = pack(torus, layout=layout)
        random = query(pk, u, 1).probes
        rays = trace(pk, torus.size, origins, dirs, epsilon=0.05 * torus.finest_cell)
        assert rays["hit"].mean() > 0.3  # the rays do reach the surface
        worst = (torus.max_level + 2) * pk.uniforms["adf_hash_max_probes"]
        assert random.max() <= worst and rays["probes"].max() <= worst
        measured[layout] = (random.mean(), rays["probes"].mean())
    with capsys.disabled():
        print("\nprobes/query (random, rays):", {k: (round(a, 2), round(b, 2)) for k, (a, b) in measured.items()})
    assert measured["hash"][1] < 4.0
    assert measured["hash_opt"][0] < measured["hash"][0] and measured["hash_opt"][1] < measured["hash"][1]
    assert measured["grid"][0] < 1.3 and measured["grid"][1] < 1.5


def test_grid_level_extremes(adfs):
    adf = adfs["sphere-boundary-7"]
    u = np.random.default_rng(5).random((20_000, 3))
    expected = locate(adf, u)[0]
    for g in (0, 3, adf.max_level):
        pk = pack(adf, layout="grid", grid_level=g)
        assert pk.uniforms["adf_grid_level"] == g
        np.testing.assert_array_equal(query(pk, u, 2).leaf, expected)
    full = pack(adf, layout="grid", grid_level=adf.max_level)
    assert np.all(query(full, u, 5).probes == 1)  # a complete grid answers every query in one fetch
    with pytest.raises(ValueError):
        pack(adf, layout="grid", grid_level=adf.max_level + 1)


# ------------------------------------------------------------------ the hash
def test_hash_is_32bit_wraparound():
    """numpy uint32 must equal the GLSL uint arithmetic, i.e. Python ints masked to 32 bits."""
    def reference(level, x, y, z):
        m = 0xFFFFFFFF
        h = ((x * 73856093) & m) ^ ((y * 19349663) & m) ^ ((z * 83492791) & m) ^ ((level * 2654435761) & m)
        h ^= h >> 16
        h = (h * 0x85EBCA6B) & m
        h ^= h >> 13
        h = (h * 0xC2B2AE35) & m
        return h ^ (h >> 16)

    rng = np.random.default_rng(6)
    coord = rng.integers(0, 4096, (500, 3))
    level = rng.integers(0, 13, 500)
    got = cell_hash(level, coord)
    assert got.dtype == np.uint32
    assert got.tolist() == [reference(int(lv), *map(int, c)) for lv, c in zip(level, coord, strict=True)]


def test_glsl_constants_match_the_model():
    src = (LIB / "adf_query.glsl").read_text()
    for constant in ("73856093u", "19349663u", "83492791u", "2654435761u", "0x85EBCA6Bu", "0xC2B2AE35u"):
        assert constant in src
    assert f"ADF_ABSENT = {query_model.ABSENT};" in src
    code = re.sub(r"//.*", "", src)
    assert not re.search(r"^\s*(#version|uniform|in|out|layout|precision)\b", code, re.M)


# ----------------------------------------------------------- the textures
def test_interface_matches_pack(packs):
    iface = json.loads((LIB / "adf_query.interface.json").read_text())
    assert set(iface) == {"samplers", "uniforms", "defines"}
    samplers = {s["name"]: s["type"] for s in iface["samplers"]}
    uniforms = {u["name"]: u["type"] for u in iface["uniforms"]}
    assert set(samplers) == set(TEXTURE_NAMES)
    assert set(uniforms) == set(UNIFORM_NAMES) | {"adf_size"}
    for pk in packs.values():
        assert set(pk.textures) == set(samplers)
        assert set(pk.uniforms) == set(UNIFORM_NAMES)
        for name, tex in pk.textures.items():
            assert tex.ndim == {"FLOAT_2D": 3, "FLOAT_3D": 4}[samplers[name]]
        # Each uniform has its declared type (adf_sheet_half, the shell's half thickness, is the one float;
        # the 16-bit brick grid's coarse ends are two ivec4).
        def typed(v, t):
            if t == "ivec4":
                return isinstance(v, list) and len(v) == 4 and all(isinstance(x, int) and -2**31 <= x < 2**31
                                                                    for x in v)
            return isinstance(v, {"int": int, "float": float}[t])
        assert all(typed(v, uniforms[k]) for k, v in pk.uniforms.items())


def test_textures_within_limits_and_bytes(packs):
    for pk in packs.values():
        for name, tex in pk.textures.items():
            # Blender has no RGB32F; uint16 (the brick atlases, a 16-bit index grid) uploads as R16 unorm.
            assert tex.shape[-1] in (1, 2, 4), name
            assert tex.dtype == np.float32 or (
                tex.dtype == np.uint16 and name in ("adf_bricks", "adf_brick_normals", "adf_leaves", "adf_grid"))
            limit = MAX_2D_SIDE if tex.ndim == 3 else MAX_3D_SIDE
            assert max(tex.shape[:-1]) <= limit, name
            assert pk.bytes[name] == tex.nbytes
        assert pk.bytes["total"] == sum(t.nbytes for t in pk.textures.values())


def test_forced_small_width_wraps_without_loss(adfs):
    adf = adfs["torus-surface-6"]
    pk = pack(adf, normals=True, layout="hash", texture_width=64)
    for name in ("adf_hash", "adf_leaves", "adf_normals"):
        assert pk.textures[name].shape[1] == pk.uniforms[f"{name}_width"] == 64
    assert pk.textures["adf_leaves"].shape[0] == -(-2 * adf.leaf_count // 64)
    u = np.random.default_rng(7).random((20_000, 3))
    np.testing.assert_array_equal(query(pk, u, 1).leaf, locate(adf, u)[0])
    np.testing.assert_allclose(smooth_normal(adf, pk, u), smooth_normal(adf, pack(adf, normals=True, layout="hash"), u))


def test_wrap_rows_widens_then_refuses():
    data = np.arange(200 * 4, dtype=np.float32).reshape(200, 4)
    assert wrap_rows(data, width=8, max_side=16).shape == (13, 16, 4)  # 25 rows of 8 would not fit: widened
    with pytest.raises(TextureLimitError, match="do not fit"):
        wrap_rows(data, width=8, max_side=8)
    np.testing.assert_array_equal(wrap_rows(data, width=8).reshape(-1, 4)[:200], data)


def test_integers_are_exact_and_keys_decode(adfs):
    adf = adfs["sphere-boundary-7"]
    pk = pack(adf, normals=True, layout="hash")
    table = pk.textures["adf_hash"].reshape(-1, 4)[: pk.uniforms["adf_hash_size"]]
    assert np.all(table == np.rint(table)) and np.abs(table).max() < MAX_EXACT_INT
    used = table[:, 0] >= 0
    cells = all_cells(adf)
    ka, kb = key_pair(cells.level, cells.coord)
    stored = {(int(a), int(b), int(p)) for a, b, p in table[used, :3]}
    assert stored == set(zip(ka.tolist(), kb.tolist(), cells.payload.tolist(), strict=True))
    leaves = pk.textures["adf_leaves"].reshape(-1, 8)[: adf.leaf_count]
    np.testing.assert_array_equal(leaves, adf.leaf_corner_values())
    packed = pk.textures["adf_normals"]
    assert np.all(packed == np.rint(packed)) and packed.max() < MAX_EXACT_INT


def test_pack_is_deterministic(adfs):
    adf = adfs["torus-surface-6"]
    for layout in LAYOUTS:
        a, b = pack(adf, normals=True, layout=layout), pack(adf, normals=True, layout=layout)
        assert a.uniforms == b.uniforms and a.bytes == b.bytes
        for name in a.textures:
            np.testing.assert_array_equal(a.textures[name], b.textures[name])


def test_bad_arguments(adfs):
    adf = adfs["box-global-5"]
    with pytest.raises(ValueError, match="layout"):
        pack(adf, layout="octree")
    with pytest.raises(ValueError, match="normal_format"):
        pack(adf, normals=True, normal_format="rgb16")


# ------------------------------------------------------------- the normals
def _coarse_fine_face_points(adf: ADF, rng: np.random.Generator):
    """Points on faces where a leaf meets finer leaves, and the face's outward axis direction."""
    level = adf.leaf_level.astype(np.int64)
    points, dirs = [], []
    for axis in range(3):
        for side in (-1, 1):
            nb = adf.leaf_coord.copy()
            nb[:, axis] += side
            idx = np.flatnonzero((nb[:, axis] >= 0) & (nb[:, axis] < (1 << level)))
            start = lattice.morton_encode(nb[idx] << (adf.max_level - level[idx])[:, None])
            other = np.searchsorted(adf.leaf_start, start, side="right") - 1
            coarse = idx[adf.leaf_level[other] > level[idx]]
            r = rng.random((len(coarse), 3))
            r[:, axis] = (side + 1) // 2
            points.append((adf.leaf_coord[coarse] + r) / (1 << level[coarse])[:, None])
            d = np.zeros((len(coarse), 3))
            d[:, axis] = side
            dirs.append(d)
    return np.concatenate(points), np.concatenate(dirs)


def test_normals_are_unit_and_continuous_across_coarse_fine_faces(adfs):
    adf = adfs["torus-surface-6"]
    u, d = _coarse_fine_face_points(adf, np.random.default_rng(8))
    assert len(u) > 1000
    eps = 1e-9  # both sides of the face, far below any cell size
    jumps = {}
    for fmt in gpu_normals.NORMAL_FORMATS:
        pk = pack(adf, normals=True, normal_format=fmt, layout="brick" if fmt == "oct16" else "hash")
        inside, outside = smooth_normal(adf, pk, u - eps * d), smooth_normal(adf, pk, u + eps * d)
        np.testing.assert_allclose(np.linalg.norm(inside, axis=1), 1.0, atol=1e-12)
        jumps[fmt] = np.linalg.norm(inside - outside, axis=1).max()
    raw_in, raw_out = gradient(adf, u - eps * d), gradient(adf, u + eps * d)
    raw_in /= np.linalg.norm(raw_in, axis=1, keepdims=True)
    raw_out /= np.linalg.norm(raw_out, axis=1, keepdims=True)
    raw_jump = np.linalg.norm(raw_in - raw_out, axis=1).max()
    assert jumps["float"] < 1e-6  # exact continuity, up to float32 storage
    assert jumps["rgb8"] < 2e-2  # continuity up to the 8-bit quantisation
    assert jumps["oct16"] < 2e-2  # octahedral 2 x 8 bits: the same
    assert raw_jump > 0.05  # while the raw trilinear gradient does jump


def test_normals_point_along_the_gradient(adfs):
    adf = adfs["torus-surface-6"]
    pk = pack(adf, normals=True, layout="hash")
    u = np.random.default_rng(9).random((20_000, 3))
    near = np.abs(sample(adf, u)) < 2 * adf.finest_cell
    g = gradient(adf, u[near])
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    assert np.median(np.einsum("ij,ij->i", smooth_normal(adf, pk, u[near]), g)) > 0.99


def test_rgb8_round_trip_and_bytes(adfs):
    n = np.random.default_rng(10).normal(size=(1000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    decoded = gpu_normals.decode_rgb8(gpu_normals.encode_rgb8(n))
    assert np.abs(decoded - n).max() <= 0.5 / 127 + 1e-12
    adf = adfs["box-global-5"]
    pk = pack(adf, normals=True, layout="hash")
    assert pk.logical_bytes["adf_normals"] == 24 * adf.leaf_count  # the seed's 24-bit texel per corner
    assert pk.bytes["adf_normals"] >= 32 * adf.leaf_count
    no_normals = pack(adf, layout="hash")
    assert no_normals.uniforms["adf_normal_mode"] == 0
    g = gradient(adf, np.full((1, 3), 0.3))
    np.testing.assert_allclose(smooth_normal(adf, no_normals, np.full((1, 3), 0.3)), g / np.linalg.norm(g))


@pytest.mark.parametrize("level", [0, 1, 2])
def test_tiny_trees(level):
    adf = _unit(_build(trimesh.creation.box(), "surface", level))
    u = np.concatenate([np.random.default_rng(11).random((2000, 3)), np.eye(3), [[0, 0, 0], [1, 1, 1]]])
    for layout in LAYOUTS:
        pk = pack(adf, normals=True, layout=layout)
        _assert_same_leaf(adf, pk, query(pk, u, 1), locate(adf, u)[0])
        assert np.all(np.isfinite(smooth_normal(adf, pk, u)))
