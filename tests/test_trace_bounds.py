"""The packs' sublevel boxes (``adf_addon/gpu/trace_bounds.py``): exact, tight, and invisible in the images.

Rays start where they enter the box of the row for ``iso + eps`` instead of at the padded cube, so the box
must hold every point where the reconstructed field is at or below that threshold (or a hit is lost), and
should be no larger than that set's box (or nothing is gained).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

from adf_addon.core import BuildParams, Mesh, build, sample
from adf_addon.gpu import pack as make_pack
from adf_addon.gpu.trace_bounds import THRESHOLD_CELLS, adf_table, box_for, read_slack
from adf_addon.shading import camera as cam
from adf_addon.shading.trace_settings import TraceSettings


def _mesh(tm) -> Mesh:
    return Mesh.from_arrays(tm.vertices, tm.faces)


@pytest.fixture(scope="module")
def slab():
    """A level-6 surface ADF of a long thin box (its surface's box is far smaller than the padded cube)."""
    tm = trimesh.creation.box(extents=(2.0, 0.6, 0.3))
    tm.apply_transform(trimesh.transformations.rotation_matrix(0.3, (0, 0, 1)))
    return build(_mesh(tm), BuildParams(kind="surface", max_level=6))


@pytest.fixture(scope="module")
def torus():
    tm = trimesh.creation.torus(major_radius=1.0, minor_radius=0.3)
    return build(_mesh(tm), BuildParams(kind="surface", max_level=5))


def _field_points(adf, n: int = 150_000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """u-space points (random, plus every sample and every leaf centre) and the ADF's field there."""
    rng = np.random.default_rng(seed)
    span = np.left_shift(1, adf.max_level - adf.leaf_level.astype(np.int64))[:, None]
    centres = (adf.leaf_coord * span + 0.5 * span) / float(1 << adf.max_level)
    u = np.concatenate([rng.random((n, 3)), adf.sample_lattice / float(1 << adf.max_level), centres])
    return u, sample(adf, adf.origin + u * adf.size)


@pytest.mark.parametrize("name", ["slab", "torus"])
def test_every_point_at_or_below_a_row_lies_in_its_box_and_the_box_is_tight(request, name):
    adf = request.getfixturevalue(name)
    rows = adf_table(adf)
    assert [r[0] for r in rows] == [s * adf.finest_cell for s in THRESHOLD_CELLS]
    u, f = _field_points(adf)
    cell_u = 1.0 / (1 << adf.max_level)
    for row in rows:
        t, lo, hi = row[0], np.array(row[1:4]), np.array(row[4:7])
        inside = f <= t
        if not inside.any():
            continue
        # Exact: no point of the set outside the box (the field is the trilinear the table solved).
        assert np.all(u[inside] >= lo - 1e-9) and np.all(u[inside] <= hi + 1e-9), t
        # Tight: the set reaches within one finest cell of every face (the points are that dense near it).
        assert np.all(u[inside].min(axis=0) - lo <= cell_u) and np.all(hi - u[inside].max(axis=0) <= cell_u), t
    # The surface's row is well inside the padded cube for the slab.
    lo, hi = box_for(rows, TraceSettings().eps_mesh(adf))
    if name == "slab":
        assert np.prod(hi - lo) < 0.2


def test_box_for_takes_the_row_at_or_above_and_the_cube_beyond():
    rows = [[-1.0, 0.4, 0.4, 0.4, 0.6, 0.6, 0.6], [0.0, 0.3, 0.3, 0.3, 0.7, 0.7, 0.7],
            [1.0, 0.1, 0.1, 0.1, 0.9, 0.9, 0.9]]
    assert box_for(rows, -5.0)[0].tolist() == [0.4] * 3
    assert box_for(rows, -0.5)[0].tolist() == [0.3] * 3
    assert box_for(rows, 0.0)[1].tolist() == [0.7] * 3
    assert box_for(rows, 0.5)[0].tolist() == [0.1] * 3
    for beyond in (rows, None, []):
        lo, hi = box_for(beyond, 2.0)
        assert lo.tolist() == [0.0] * 3 and hi.tolist() == [1.0] * 3


def test_slack_widens_the_rows_by_the_quantisation(slab):
    plain, slack = read_slack(slab, quantised=False), read_slack(slab, quantised=True)
    assert 0.0 < plain < slack < 1e-3 * slab.finest_cell
    exact, widened = adf_table(slab), adf_table(slab, 0.02 * slab.size)
    for a, b in zip(exact, widened, strict=True):
        assert np.all(np.array(b[1:4]) <= np.array(a[1:4]) + 1e-12)
        assert np.all(np.array(b[4:7]) >= np.array(a[4:7]) - 1e-12)
    assert any(b[1] < a[1] for a, b in zip(exact, widened, strict=True))
    # Every layout's pack carries its rows; the quantised brick pack's are at least as wide as grid's.
    grid, brick = make_pack(slab, layout="grid"), make_pack(slab, layout="brick")
    for a, b in zip(grid.trace_bounds, brick.trace_bounds, strict=True):
        assert np.all(np.array(b[1:4]) <= np.array(a[1:4])) and np.all(np.array(b[4:7]) >= np.array(a[4:7]))


def test_sheet_leaves_are_in_every_row():
    """A plate thinner than a cell: its sheet leaves' field dips between their corners, so they always count."""
    from benchmarks.sheets import scenes

    adf = build(scenes.box_plate(tilted=True), BuildParams(kind="surface", max_level=5))
    assert adf.sheet_count
    leaf = adf.sheet_leaf.astype(np.int64)
    span = np.left_shift(1, adf.max_level - adf.leaf_level[leaf].astype(np.int64))[:, None]
    lo = adf.leaf_coord[leaf] * span / float(1 << adf.max_level)
    hi = lo + span / float(1 << adf.max_level)
    for row in adf_table(adf):
        assert np.all(lo >= np.array(row[1:4]) - 1e-12) and np.all(hi <= np.array(row[4:7]) + 1e-12)


def test_lattice_table_holds_the_dense_grids_sublevel_sets():
    from benchmarks.tradeoff.dense import lattice_table

    n = 33
    axis = np.linspace(0.0, 1.0, n)
    z, y, x = np.meshgrid(axis, axis, axis, indexing="ij")
    values = (np.sqrt((x - 0.3) ** 2 + (y - 0.6) ** 2 + (z - 0.5) ** 2) - 0.15).astype(np.float32)
    finest = 1.0 / (n - 1)
    for row in lattice_table(values, finest, 1.0):
        t, lo, hi = row[0], np.array(row[1:4]), np.array(row[4:7])
        r = 0.15 + t
        if r <= 0:
            assert np.all(lo > hi) or np.all(lo <= hi)  # empty or a point-sized set: nothing to hold
            continue
        centre = np.array([0.3, 0.6, 0.5])
        assert np.all(lo <= np.maximum(centre - r, 0.0) + 1e-9) and np.all(hi >= np.minimum(centre + r, 1.0) - 1e-9)
        assert np.all(lo >= centre - r - 2 * finest - 1e-9) or r > 0.5


# ------------------------------------------------------------------ images: the box changes no pixel
@pytest.mark.gl
@pytest.mark.parametrize("layout", ["grid", "brick"])
def test_tracing_from_the_box_draws_the_same_surface_in_fewer_iterations(ctx, slab, layout):
    from adf_addon.gl.renderer import TraceRenderer

    packed = make_pack(slab, layout=layout)
    cube = dataclasses.replace(packed, trace_bounds=[])
    with_box, without = TraceRenderer(slab, pack=packed), TraceRenderer(slab, pack=cube)
    lo, hi = slab.origin, slab.origin + slab.size
    centre = 0.5 * (lo + hi)
    cameras = {v: cam.frame_bounds(lo, hi, v) for v in ("iso", "front", "top")}
    # Inside the cube but outside the slab's box, and inside the slab (the near plane cuts the solid).
    cameras["inside_cube"] = cam.Camera(cam.look_at(centre + (0.0, -0.45 * slab.size, 0.1), centre, (0, 0, 1)),
                                        cam.perspective(60, 1.0, 1e-3, 10.0))
    cameras["inside_solid"] = cam.Camera(cam.look_at(centre, centre + (1.0, 0.2, 0.0), (0, 0, 1)),
                                         cam.perspective(60, 1.0, 1e-3, 10.0))
    eps = TraceSettings().eps_mesh(slab)
    settings = [TraceSettings(keep_misses=True), TraceSettings(keep_misses=True, iso=3 * slab.finest_cell),
                TraceSettings(keep_misses=True, iso=-0.5 * slab.finest_cell)]
    try:
        for name, camera in cameras.items():
            for st in settings:
                a, b = with_box.render(camera, (96, 96), st), without.render(camera, (96, 96), st)
                assert np.array_equal(a.hit_mask, b.hit_mask), (name, st.iso)
                both = a.hit_mask
                if both.any():
                    gap = np.linalg.norm(a.hit[both][:, :3] - b.hit[both][:, :3], axis=1) * slab.size
                    assert np.percentile(gap, 99) <= eps and gap.max() <= 4 * eps, (name, st.iso)
                traced = b.status > 0
                assert a.stats[..., 0][traced].sum() <= b.stats[..., 0][traced].sum(), (name, st.iso)
        # A ray through the cube that misses the slab's box is a miss after no query.
        img = with_box.render(cameras["top"], (96, 96), settings[0])
        assert np.any((img.status == 2) & (img.stats[..., 0] == 0))
    finally:
        with_box.release()
        without.release()
