"""Sheets (zero-thickness and sub-cell-thin parts) get a thin closed shell; closed parts stay put."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from adf_addon.core import BuildParams, Mesh, ParameterError, SignedDistance, build, sample, storage
from adf_addon.core.build import cubic_domain
from adf_addon.core.sheets import detect, sheet_field
from adf_addon.core.tolerance import tol
from benchmarks.sheets import scenes


def _finest(mesh, level=8):
    return cubic_domain(mesh, BuildParams().padding)[1] / 2**level


@pytest.fixture(scope="module")
def mixed():
    mesh = scenes.sphere_with_sheet()
    return mesh, SignedDistance(mesh)


def test_detect_mixed_mesh(mixed):
    mesh, distance = mixed
    found = detect(mesh, distance, _finest(mesh))
    truth = scenes.sheet_faces_of_mixed(mesh)
    assert not found.faces[~truth].any(), "no triangle of the closed sphere is a sheet"
    r = np.linalg.norm(mesh.vertices[mesh.faces].mean(axis=1), axis=1)
    # Every sheet triangle outside the sphere is found; those buried inside it (invisible) are left alone.
    assert found.faces[truth & (r > 0.51)].all() and not found.faces[truth & (r < 0.48)].any()
    assert found.faces.sum() > 100


@pytest.mark.parametrize("shape", ["sphere", "torus", "spot"])
def test_closed_meshes_have_no_sheets(shape, real_meshes):
    if shape == "spot":
        mesh = real_meshes["spot.obj"]
    else:
        tm = (trimesh.creation.icosphere(subdivisions=4) if shape == "sphere"
              else trimesh.creation.torus(1.0, 0.35, major_sections=64, minor_sections=32))
        mesh = Mesh.from_arrays(tm.vertices, tm.faces)
    assert detect(mesh, SignedDistance(mesh), _finest(mesh)).count == 0


def test_field_is_a_shell_of_the_given_thickness():
    mesh = scenes.tilted_disc()
    distance = SignedDistance(mesh)
    field, sheets = sheet_field(distance, 0.01, _finest(mesh))
    assert sheets.count == len(mesh.faces)
    a, b, c = (mesh.vertices[mesh.faces[:, k]] for k in range(3))
    n = np.cross(b[0] - a[0], c[0] - a[0])
    n /= np.linalg.norm(n)
    on = (a + b + c)[:20] / 3.0  # centroids, well inside the disc
    for z in (0.0, 0.002, 0.005, 0.03):
        for side in (1.0, -1.0):
            np.testing.assert_allclose(field.signed(on + side * z * n), z - 0.005, atol=1e-9)
    assert sheet_field(distance, 0.0, _finest(mesh)) == (distance, None)  # off: the plain oracle


def test_closed_part_is_not_offset(mixed):
    mesh, distance = mixed
    field, _ = sheet_field(distance, 0.01, _finest(mesh))
    rng = np.random.default_rng(0)
    p = rng.normal(size=(4000, 3))
    p = 0.5 * p / np.linalg.norm(p, axis=1)[:, None] * rng.uniform(0.97, 1.03, (4000, 1))
    p = p[p[:, 0] < 0.0]  # the side of the sphere away from the sheet (it starts at x = 0.35)
    np.testing.assert_array_equal(field.signed(p), distance.signed(p))


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf"), True])
def test_thickness_is_validated(bad):
    with pytest.raises(ParameterError, match="thickness"):
        BuildParams(thickness=bad)


def test_stats_say_where_and_storage_keeps_it(tmp_path):
    from adf_addon.cli.commands import format_stats
    from adf_addon.core.stats import summary

    mesh = scenes.box_plate(tilted=True)
    adf = build(mesh, BuildParams(max_level=6))
    sheets = adf.info["sheets"]
    assert sheets["faces"] == 4 and sheets["parts"] == 2  # the plate's top and bottom, not its sides
    assert sheets["thickness"] == pytest.approx(tol.sheet_thickness_cells * adf.finest_cell)
    assert adf.sheet_count > 0 and sheets["sheet_leaves"] == adf.sheet_count
    lo, hi = mesh.bounds
    for part in sheets["largest_parts"]:
        assert np.all(np.array(part["bounds"][0]) >= lo - 1e-12) and np.all(np.array(part["bounds"][1]) <= hi + 1e-12)
    path = tmp_path / "plate.npz"
    storage.save(adf, path)
    again = storage.load(path)
    assert again.info["sheets"] == json.loads(json.dumps(sheets)) and again.params["thickness"] is None
    # The sheet leaves survive the round trip: same table, same half thickness, same field.
    np.testing.assert_array_equal(again.sheet_leaf, adf.sheet_leaf)
    np.testing.assert_array_equal(again.sheet_mask, adf.sheet_mask)
    assert again.sheet_half == adf.sheet_half == 0.5 * sheets["thickness"]
    p = mesh.vertices[mesh.faces].mean(axis=1)
    np.testing.assert_array_equal(sample(again, p), sample(adf, p))
    text = format_stats(summary(again))
    assert "given a shell" in text and f"({adf.sheet_count} sheet leaves, {adf.rim_count} rim leaves)" in text
    # A closed plate's sheet faces meet its (thin) sides at every edge: junctions, no rim (core/rims.py).
    assert adf.rim_count == 0 and summary(again)["sheets"]["rim_leaves"] == 0
    off = build(mesh, BuildParams(max_level=6, thickness=0.0))
    assert off.info["sheets"] is None
    assert not any(line.startswith("sheets") for line in format_stats(summary(off)).splitlines())


def test_cli_thickness(tmp_path):
    from adf_addon.cli.main import main

    obj = tmp_path / "disc.obj"
    disc = scenes.tilted_disc()
    trimesh.Trimesh(disc.vertices, disc.faces).export(obj)
    for flag, expect in ((["--thickness", "0"], None), ([], 64), (["--thickness", "0.05"], 64)):
        out = tmp_path / "d.npz"
        assert main(["build", str(obj), "-o", str(out), "--max-level", "5", "--error-points", "2000", *flag]) == 0
        sheets = storage.load(out).info["sheets"]
        assert (sheets and sheets["faces"]) == expect
        if flag[1:] == ["0.05"]:
            assert sheets["thickness"] == 0.05
    assert main(["build", str(obj), "-o", str(out), "--thickness", "-1"]) == 2


def test_error_is_measured_against_the_shell():
    from adf_addon.core.stats import measure_error

    mesh = scenes.tilted_disc()
    distance = SignedDistance(mesh)
    adf = build(mesh, BuildParams(max_level=6), distance=distance)
    err = measure_error(adf, distance, n_points=5000)
    # The shell's kink on the sheet (|d| - t is V-shaped there) costs up to half a cell inside the shell ...
    assert err["band"]["max"] < 0.5 * adf.finest_cell
    # ... and the sheet lies inside the shell everywhere: the ADF is negative there, not below -t.
    on = sample(adf, mesh.vertices[mesh.faces].mean(axis=1))
    assert np.all(on < 0) and np.all(on >= -0.5 * adf.finest_cell - 1e-6)


# --- pictures: moderngl (llvmpipe here), level 8, 384² -------------------------------------------------------


def _iou(mesh, camera, max_iter=64, **params):
    adf = build(mesh, BuildParams(kind="surface", max_level=8, **params))
    return scenes.silhouette(adf, mesh, camera, max_iter)["iou"]


def test_picture_tilted_disc_oblique():
    mesh = scenes.tilted_disc()
    camera = scenes.plane_camera(mesh, scenes.OBLIQUE_DEG)
    assert _iou(mesh, camera, thickness=0.0) < 0.05  # what issue 14 saw
    assert _iou(mesh, camera) >= 0.98


def test_picture_tilted_disc_grazing():
    """3° above the plane: the sheet leaves hold a 0.05-cell shell, so the silhouette (~14 px tall) gains only
    the shell plus the tracer's tolerance (0.987 measured; a one-cell shell without sheet leaves: 0.906).
    Also at the default iteration cap."""
    mesh = scenes.tilted_disc()
    camera = scenes.plane_camera(mesh, scenes.GRAZING_DEG)
    adf = build(mesh, BuildParams(kind="surface", max_level=8))
    assert adf.sheet_count > 0
    assert scenes.silhouette(adf, mesh, camera, 512)["iou"] >= 0.98
    assert scenes.silhouette(adf, mesh, camera, 64)["iou"] >= 0.98


@pytest.mark.parametrize("tilted", [True, False])
def test_picture_box_plate(tilted):
    mesh = scenes.box_plate(tilted)
    assert _iou(mesh, scenes.iso_camera(mesh), max_iter=512) >= 0.98


@pytest.mark.parametrize("view", ["iso", "grazing"])
def test_picture_rotated_blender_plane(view):
    """The Blender Plane with rotation (0.4, 0.2, 0) applied, through moderngl (tests/blender/cases_sheets.py
    draws it through the operator and the overlay): 0.994 iso, 0.988 3° above its plane."""
    mesh = scenes.rotated_plane()
    camera = scenes.iso_camera(mesh) if view == "iso" else scenes.plane_camera(mesh, scenes.GRAZING_DEG)
    assert _iou(mesh, camera, max_iter=512) >= 0.98


def test_picture_sphere_with_sheet(mixed):
    mesh, _ = mixed
    assert _iou(mesh, scenes.iso_camera(mesh), max_iter=512) >= 0.98


def test_cpu_oracle_and_gpu_query_agree_on_the_shell():
    from adf_addon.gl.gpu_sample import gpu_sample

    mesh = scenes.tilted_disc()
    adf = build(mesh, BuildParams(max_level=6))
    rng = np.random.default_rng(5)
    on = mesh.vertices[mesh.faces].mean(axis=1)
    p = np.concatenate([on, on + rng.normal(scale=adf.finest_cell, size=on.shape)])
    cpu = sample(adf, p)
    assert adf.sheet_count > 0 and np.all(cpu[: len(on)] < 0)  # the sheet is inside its shell
    # Every layout reaches the sheet leaves' masks (brick: 16-bit corners, quantisation ~1e-6 of the size).
    from adf_addon.core.sampling import gradient

    g_cpu = gradient(adf, p)
    off_fold = np.abs(cpu + adf.sheet_half) > 0.02 * adf.finest_cell  # |x| - T has a kink on the sheet itself
    for layout, atol in (("hash", 1e-6), ("grid", 1e-6), ("brick", 5e-6)):
        gpu, g_gpu = gpu_sample(adf, p, layout=layout)
        np.testing.assert_allclose(gpu, cpu, atol=atol * adf.size, err_msg=layout)
        np.testing.assert_allclose(g_gpu[off_fold], g_cpu[off_fold], atol=2e-3, err_msg=layout)


def test_the_shells_fold_does_not_warn():
    """The shell is V-shaped on the sheet (above a tight threshold there): counted apart, no warning."""
    adf = build(scenes.tilted_disc(), BuildParams(max_level=6))
    unmet = adf.info["threshold_unmet"]
    assert unmet["likely_missed_at_sheets"] > 0 and unmet["likely_missed_leaves"] == 0
    assert not any("max_level" in w for w in adf.info["warnings"])


def test_sign_inheritance_gives_the_same_shell(mixed):
    """The sample cache's sign inheritance (values within |d| of a certified sample) must not see through the
    shell: a shell sample carries no certificate, so both oracles build bit-identical ADFs."""
    mesh, distance = mixed
    params = BuildParams(max_level=6)
    fast = build(mesh, params, distance=distance)
    reference = build(mesh, params, distance=SignedDistance(mesh, sign_inheritance=False))
    assert fast.info["sign_inherited"] > 0
    np.testing.assert_array_equal(fast.leaf_level, reference.leaf_level)
    np.testing.assert_array_equal(fast.sample_value, reference.sample_value)


def test_parts_are_found_without_scipy(monkeypatch):
    """The extension ships no scipy: the stats' parts come from numpy alone (and agree with scipy's)."""
    import sys

    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from adf_addon.core.sheets import _components

    mesh = scenes.sphere_with_sheet()
    faces = mesh.faces[::3]
    k = len(faces)
    verts, inverse = np.unique(faces.ravel(), return_inverse=True)
    graph = coo_matrix((np.ones(3 * k), (np.repeat(np.arange(k), 3), k + inverse)), shape=(k + len(verts),) * 2)
    expect = connected_components(graph, directed=False)[1][:k]
    monkeypatch.setitem(sys.modules, "scipy", None)
    ours = _components(faces)
    # Same partition (labels may differ).
    assert len(np.unique(ours)) == len(np.unique(expect))
    pairs = np.unique(np.stack([ours, expect], axis=1), axis=0)
    assert len(pairs) == len(np.unique(ours))
    plate = build(scenes.box_plate(), BuildParams(max_level=5))
    assert plate.info["sheets"]["parts"] == 2


def test_query_model_matches_the_cpu_oracle_on_sheet_leaves():
    """gpu/query_model.py (the shader's numpy twin) reads the sheet masks of every layout as the shader does."""
    from adf_addon.core.sampling import gradient
    from adf_addon.gpu import pack, query_model

    mesh = scenes.tilted_disc()
    adf = build(mesh, BuildParams(max_level=6))
    rng = np.random.default_rng(2)
    on = mesh.vertices[mesh.faces].mean(axis=1)
    p = on + rng.normal(scale=0.3 * adf.finest_cell, size=on.shape)
    u = (p - adf.origin) / adf.size
    for layout in ("hash", "grid", "brick"):
        pk = pack(adf, layout=layout)
        d, res = query_model.distance(pk, u, 1, adf.size)
        assert np.count_nonzero(query_model.sheet_masks(pk, res.leaf)) > len(p) // 2, layout
        np.testing.assert_allclose(d, sample(adf, p), atol=5e-6 * adf.size, err_msg=layout)
        g, _ = query_model.gradient(pk, u, 1, adf.size)
        close = np.abs(sample(adf, p) + adf.sheet_half) > 0.02 * adf.finest_cell  # off the fold on the sheet
        np.testing.assert_allclose(g[close], gradient(adf, p)[close], atol=1e-3, err_msg=layout)


def test_sheet_leaves_straddle_the_sheet_and_their_orientation_does_not_matter():
    """Every sheet leaf of the flat disc has corners on both sides of its plane, its mask says which (up
    to a global flip), and flipping every mask leaves the field unchanged (|.|): the sheet's orientation,
    or a plate's two opposite faces, cannot matter."""
    from adf_addon.core.adf import ADF

    mesh = scenes.tilted_disc()
    adf = build(mesh, BuildParams(max_level=6))
    a, b, c = (mesh.vertices[mesh.faces[0, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n)
    height = (adf.sample_positions()[adf.leaf_corner[adf.sheet_leaf]] - a) @ n  # (K, 8)
    back = ((adf.sheet_mask[:, None].astype(int) >> np.arange(8)) & 1).astype(bool)
    clear = np.abs(height) > 1e-9
    agree = np.where(clear, back == (height < 0), True).all(axis=1)
    disagree = np.where(clear, back == (height > 0), True).all(axis=1)
    assert adf.sheet_count > 100 and np.all(agree | disagree)
    assert np.all((height.min(axis=1) < 0) & (height.max(axis=1) > 0))
    flipped = ADF(adf.origin, adf.size, adf.max_level, adf.kind, adf.leaf_level, adf.sample_value,
                  sheet_leaf=adf.sheet_leaf, sheet_mask=~adf.sheet_mask, sheet_half=adf.sheet_half,
                  rim_leaf=adf.rim_leaf, rim_value=adf.rim_value, rim_code=adf.rim_code)
    p = np.random.default_rng(4).uniform(*mesh.bounds, size=(5000, 3))
    np.testing.assert_allclose(sample(flipped, p), sample(adf, p), atol=1e-12)
