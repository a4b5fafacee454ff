"""The ``brick`` layout: bytes, quantisation bound, normals, and the ``gpu_bytes`` the CLI reports."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from adf_addon.core import BuildParams, Mesh, build, storage
from adf_addon.core.sampling import locate, sample
from adf_addon.gpu import pack, query_model
from adf_addon.gpu.bricks import Q_MAX, brick_levels, decode_oct16, encode_oct16, layout_bytes


def _build(tm: trimesh.Trimesh, kind: str, level: int, error: float = 1e-3):
    return build(Mesh.from_arrays(tm.vertices, tm.faces), BuildParams(kind=kind, max_level=level, error=error))


@pytest.fixture(scope="module")
def torus7():
    return _build(trimesh.creation.torus(1.0, 0.3), "surface", 7, 1e-4)


@pytest.fixture(scope="module")
def adfs(torus7):
    return {
        "torus-surface-7": torus7,
        "sphere-boundary-6": _build(trimesh.creation.icosphere(3), "boundary", 6),
        "box-global-4": _build(trimesh.creation.box(), "global", 4),
        "box-surface-1": _build(trimesh.creation.box(), "surface", 1),
        "box-surface-0": _build(trimesh.creation.box(), "surface", 0),
    }


def test_layout_bytes_from_counts_equal_the_pack(adfs):
    """The report formula (counts only) and the real textures agree, every option."""
    for name, adf in adfs.items():
        counts = (adf.max_level, adf.cells_per_level(), adf.leaves_per_level())
        for values in ("u16", "float32"):
            for normals in (False, True):
                pk = pack(adf, layout="brick", values=values, normals=normals)
                assert pk.bytes["total"] == layout_bytes(*counts, values=values, normals=normals), (name, values)


def test_shared_samples_cost_a_third_of_the_grid_layout(torus7):
    brick, grid = pack(torus7, layout="brick"), pack(torus7, layout="grid")
    assert brick.stats["bytes_per_leaf"] < grid.stats["bytes_per_leaf"] / 2.5
    f32 = pack(torus7, layout="brick", values="float32")
    assert brick.bytes["adf_bricks"] * 2 == f32.bytes["adf_bricks"]  # 2 B instead of 4 per lattice point
    g, b = brick_levels(torus7.max_level)
    assert brick.uniforms["adf_brick_level"] == g == torus7.max_level - 2 and b == 2
    assert brick.textures["adf_bricks"].dtype == np.uint16


def test_quantisation_error_within_the_derived_bound(torus7):
    """Corner error <= range / 131070 (+ float32 rounding), the bound the docs and tests state;
    on this ADF below 1e-3 finest cell (coarse leaves have wider ranges than bricks), while float32
    corners are exact."""
    rng = np.random.default_rng(0)
    u = rng.random((100_000, 3)).astype(np.float32).astype(np.float64)
    expected = locate(torus7, torus7.origin + u * torus7.size)[0]
    want = torus7.leaf_corner_values()[expected].astype(np.float64)
    for values in ("u16", "float32"):
        pk = pack(torus7, layout="brick", values=values)
        res = query_model.query(pk, u, 1)
        got = query_model.corner_values(pk, res.leaf).astype(np.float64)
        bound = query_model.corner_error_bound(pk, res.leaf)
        err = np.abs(got - want).max(axis=1)
        assert np.all(err <= bound)
        if values == "float32":
            assert err.max() == 0.0 and bound.max() == 0.0
        else:
            assert 0 < err.max() and bound.max() < 1e-3 * torus7.finest_cell
            assert bound[res.leaf < 0].max() < 1e-4 * torus7.finest_cell  # inside bricks
            info = pk.textures["adf_brick_info"].reshape(-1, 4)[: pk.stats["bricks"]]
            # The bound is half a step of the brick's range: a brick spans 4 finest cells, so its
            # samples spread over at most 4 sqrt(3) cells where the field is 1-Lipschitz.
            assert info[:, 1].max() <= 4 * np.sqrt(3) * torus7.finest_cell * (1 + 1e-6)
            assert np.all(pk.textures["adf_bricks"] <= Q_MAX)
        d, _ = query_model.distance(pk, u, 1, torus7.size)
        assert np.all(np.abs(d - sample(torus7, u * torus7.size + torus7.origin)) <= bound + 1e-9 * torus7.finest_cell)


def test_coarse_leaves_are_quantised_to_their_own_range(adfs):
    adf = adfs["sphere-boundary-6"]
    g, _ = brick_levels(adf.max_level)
    coarse = np.flatnonzero(adf.leaf_level <= g)
    coarse = coarse[np.argsort(adf.leaf_level[coarse], kind="stable")]  # a 16-bit grid orders them by level
    want = adf.leaf_corner_values()[coarse].astype(np.float64)
    for values in ("u16", "float32"):
        pk = pack(adf, layout="brick", values=values)
        assert pk.stats["brick_grid_bits"] == 16
        assert pk.stats["coarse_leaves"] == len(coarse) > 0
        got = query_model.corner_values(pk, np.arange(len(coarse))).astype(np.float64)
        bound = query_model.corner_error_bound(pk, np.arange(len(coarse)))
        if values == "float32":
            np.testing.assert_array_equal(pk.textures["adf_leaves"].reshape(-1, 8)[: len(coarse)], want)
            assert bound.max() == 0
        else:
            assert pk.textures["adf_leaves"].dtype == np.uint16
            span = want.max(axis=1) - want.min(axis=1)
            np.testing.assert_allclose(bound, span / 131070, rtol=1e-5, atol=1e-6 * adf.size)
        assert np.all(np.abs(got - want) <= bound[:, None])


def test_oct16_round_trip():
    n = np.random.default_rng(1).normal(size=(20_000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    back = decode_oct16(encode_oct16(n))
    angle = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n, back), -1, 1)))
    assert angle.max() < 1.0  # 2 x 8 bits: under a degree everywhere
    axes = np.concatenate([np.eye(3), -np.eye(3)])
    np.testing.assert_allclose(decode_oct16(encode_oct16(axes)), axes, atol=1e-12)
    assert encode_oct16(np.zeros((1, 3))).dtype == np.uint16  # zero vector: a valid code (+z)


def test_brick_normals_match_the_sample_normals(torus7):
    from adf_addon.gpu import normals as gpu_normals

    pk = pack(torus7, layout="brick", normals=True)
    assert pk.uniforms["adf_normal_mode"] == gpu_normals.NORMAL_MODE["oct16"]
    u = np.random.default_rng(2).random((20_000, 3))
    ref = gpu_normals.smooth_normal(torus7, pack(torus7, layout="hash", normals=True, normal_format="float"),
                                    torus7.origin + u * torus7.size)
    got = gpu_normals.smooth_normal(torus7, pk, torus7.origin + u * torus7.size)
    angle = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", ref, got), -1, 1)))
    # oct16 keeps directions only; the float reference blends the T-junction normals' unnormalised
    # interpolants, so where a leaf's corner normals disagree strongly the blends differ more.
    assert np.percentile(angle, 99) < 1.0 and np.percentile(angle, 99.9) < 5.0


def test_brick_layout_refuses_other_normal_formats(torus7):
    with pytest.raises(ValueError, match="oct16"):
        pack(torus7, layout="brick", normals=True, normal_format="rgb8")
    with pytest.raises(ValueError, match="values"):
        pack(torus7, layout="brick", values="u8")


def test_cli_stats_and_render_report_gpu_bytes(torus7, tmp_path, capsys, ctx):
    from adf_addon.cli.main import main

    path = tmp_path / "t.npz"
    storage.save(torus7, path)
    assert main(["stats", str(path), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["gpu_layout"] == "brick" and stats["gpu_bytes"] == pack(torus7).bytes["total"]
    assert stats["gpu_bytes_with_normals"] == pack(torus7, normals=True).bytes["total"]
    for layout in ("brick", "grid"):
        assert main(["render", str(path), "-o", str(tmp_path / "r.png"), "--size", "48", "48", "--repeat", "1",
                     "--layout", layout, "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["gpu_bytes"] == pack(torus7, layout=layout).bytes["total"] and out["layout"] == layout
        assert out["hit_pixels"] > 0


def test_auto_layout_is_brick_unless_grid_is_smaller(torus7):
    from adf_addon.gpu.pack import choose_layout, grid_layout_bytes

    assert choose_layout(torus7) == "brick" and pack(torus7).layout == "brick"
    # The grid layout's bytes from the counts match its pack within the padding of two 4096-texel rows.
    real = pack(torus7, layout="grid").bytes["total"]
    assert 0 <= real - grid_layout_bytes(torus7) <= 2 * 4096 * 16 + 64
    # A level-9 ADF with few leaves: the brick layout's 128^3 index grid (8 MiB) outweighs the grid layout.
    sparse = _build(trimesh.creation.box(), "boundary", 9, 1e-2)
    assert choose_layout(sparse) == "grid" and pack(sparse).layout == "grid"
    assert pack(sparse, layout="brick").bytes["total"] > pack(sparse, layout="grid").bytes["total"]


def test_coarse_end_slots_round_trip():
    from adf_addon.gpu.bricks import coarse_end_uniforms, coarse_ends

    ends = np.sort(np.random.default_rng(3).integers(0, 65536, 16))
    u = coarse_end_uniforms(ends)
    words = u["adf_coarse_ends_lo"] + u["adf_coarse_ends_hi"]
    assert len(words) == 8 and all(-2**31 <= w < 2**31 for w in words)  # what a GLSL int holds
    np.testing.assert_array_equal(coarse_ends(json.loads(json.dumps(u))), ends)
    # Slots past the last end hold 65535, so a coarse id's level is the number of slots <= it.
    np.testing.assert_array_equal(coarse_ends(coarse_end_uniforms([7, 9]))[:3], [7, 9, 65535])
    slots = coarse_ends(coarse_end_uniforms([7, 9, 20]))
    assert [int((slots <= v).sum()) for v in (0, 6, 7, 8, 9, 19)] == [0, 0, 1, 1, 2, 2]
    assert u["adf_coarse_count"] == ends[-1] and coarse_end_uniforms([])["adf_coarse_count"] == 0


@pytest.mark.parametrize("name", ["torus-surface-7", "sphere-boundary-6", "box-global-4"])
def test_16_and_32_bit_grids_find_the_same_leaves(adfs, name):
    """Both forms of the index grid answer every query with the same leaf, level and corners; the
    16-bit one takes half the grid's bytes."""
    from adf_addon.gpu.bricks import brick_textures

    adf = adfs[name]
    p16, p32 = (pack(adf, layout="brick", brick_grid_bits=b) for b in (16, 32))
    assert p16.textures["adf_grid"].dtype == np.uint16 and p32.textures["adf_grid"].dtype == np.float32
    assert 2 * p16.bytes["adf_grid"] == p32.bytes["adf_grid"]
    assert p16.stats["brick_grid_bits"] == 16 and p32.stats["brick_grid_bits"] == 32
    u = np.random.default_rng(5).random((20_000, 3))
    r16, r32 = query_model.brick_query(p16, u), query_model.brick_query(p32, u)
    np.testing.assert_array_equal(r16.level, r32.level)
    np.testing.assert_array_equal(r16.probes, r32.probes)
    coarse = r16.leaf >= 0
    np.testing.assert_array_equal(coarse, r32.leaf >= 0)
    np.testing.assert_array_equal(r16.leaf[~coarse], r32.leaf[~coarse])  # brick handles: position in the cubes
    leaf16 = brick_textures(adf, grid_bits=16).coarse_leaf[r16.leaf[coarse]]
    leaf32 = brick_textures(adf, grid_bits=32).coarse_leaf[r32.leaf[coarse]]
    np.testing.assert_array_equal(leaf16, leaf32)
    np.testing.assert_array_equal(leaf16, locate(adf, adf.origin + u[coarse] * adf.size)[0])
    np.testing.assert_array_equal(query_model.corner_values(p16, r16.leaf), query_model.corner_values(p32, r32.leaf))


def test_16_bit_grid_only_where_it_fits():
    from adf_addon.gpu.bricks import GRID16_MAX_LEVEL, grid_is_16bit

    assert grid_is_16bit(6, 30_000, 35_536) and not grid_is_16bit(6, 30_000, 35_537)
    assert not grid_is_16bit(GRID16_MAX_LEVEL + 1, 1, 1)
    with pytest.raises(ValueError, match="grid_bits"):
        pack(build(Mesh.from_arrays(trimesh.creation.box().vertices, trimesh.creation.box().faces),
                   BuildParams(max_level=3)), layout="brick", brick_grid_bits=8)
