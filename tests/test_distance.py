"""The signed-distance oracle: exact magnitudes, negative inside, robust sign on open meshes."""

import numpy as np

from adf_addon.core import SignedDistance


def test_sphere_distances_are_exact_and_negative_inside(sphere_mesh):
    mesh, tess = sphere_mesh
    rng = np.random.default_rng(3)
    p = rng.uniform(-2, 2, (20000, 3))
    d = SignedDistance(mesh).signed(p)
    analytic = np.linalg.norm(p, axis=1) - 1.0
    assert np.abs(d - analytic).max() <= tess + 1e-9
    assert np.all(d[analytic < -2 * tess] < 0) and np.all(d[analytic > 2 * tess] > 0)


def test_open_mesh_sign_matches_exact_winding_number(real_meshes):
    import igl

    for name, mesh in real_meshes.items():
        oracle = SignedDistance(mesh)
        lo, hi = mesh.bounds
        rng = np.random.default_rng(7)
        p = rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), (4000, 3))
        exact_w = igl.winding_number(mesh.vertices, mesh.faces, p)
        d = oracle.signed(p)
        far = np.abs(d) > 0.01 * (hi - lo).max()
        clear = far & (np.abs(exact_w - 0.5) > 0.05)
        assert np.all((d[clear] < 0) == (exact_w[clear] > 0.5)), name
        assert clear.mean() > 0.8, name


def test_far_from_origin_keeps_precision(sphere_mesh):
    mesh, tess = sphere_mesh
    from adf_addon.core import Mesh

    offset = np.array([1e6, -1e6, 1e6])
    far = Mesh.from_arrays(mesh.vertices + offset, mesh.faces)
    p = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [1.5, 0.0, 0.0]])
    d = SignedDistance(far).signed(p + offset)
    assert np.allclose(d, [-1.0, -0.5, 0.5], atol=tess + 1e-9)


def test_two_pass_sign_is_the_exact_winding_numbers(real_meshes):
    """The coarse first pass only decides where it is clearly away from 0.5; near it the sign is the *exact*
    winding number's (the hole caps' exact value and the nearest integer), never the approximation's."""
    import trimesh

    from adf_addon.core import Mesh
    from adf_addon.core.libigl import igl_module
    from adf_addon.core.tolerance import tol

    sliver = trimesh.creation.cylinder(radius=0.5, height=1.0, sections=64)  # long thin triangles
    meshes = {**real_meshes, "cylinder": Mesh.from_arrays(sliver.vertices, sliver.faces)}
    rechecked, disagreed = {}, {}
    for name, mesh in meshes.items():
        oracle = SignedDistance(mesh)
        lo, hi = mesh.bounds
        rng = np.random.default_rng(11)
        box = rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), (150_000, 3))
        # Points near the surface, where the winding number swings fastest.
        tri = mesh.vertices[mesh.faces[rng.integers(0, len(mesh.faces), 150_000)]].mean(axis=1)
        near = tri + rng.normal(scale=0.002 * (hi - lo).max(), size=tri.shape)
        q = oracle._local(np.concatenate([box, near]))
        reference = oracle._wn.winding_number(q, tol.winding_reference_accuracy)
        coarse = oracle._wn.winding_number(q, tol.winding_fast_accuracy)
        inside = oracle.inside(q)
        # Away from 1/2 the approximation and the exact value agree; near it, the exact value decides.
        far = np.abs(reference - 0.5) >= 0.05
        assert np.array_equal(inside[far], reference[far] > 0.5), name
        pick = np.union1d(np.flatnonzero(~far), rng.choice(len(q), 1500, replace=False))
        # A point on the surface to within 1e-6 of the mesh's size has no meaningful side (its value is ±|d| ≈ 0,
        # the same float32 either way for the domain; no winding number is well conditioned there): not judged.
        pick = pick[oracle.unsigned(q[pick] + oracle.center) > 1e-6 * (hi - lo).max()]
        exact = np.asarray(igl_module().winding_number(oracle._v, oracle._f, q[pick])).reshape(-1)
        assert np.array_equal(inside[pick], exact > 0.5), name
        disagreed[name] = int(np.count_nonzero((reference[pick] > 0.5) != (exact > 0.5)))
        rechecked[name] = int(np.count_nonzero(np.abs(coarse - tol.winding_inside) < tol.winding_recheck_margin))
        # The margin is wide against what the coarse pass actually errs by.
        worst = np.abs(coarse - reference).max()
        assert worst < tol.winding_recheck_margin / 2, (name, worst)
    print("reference signs the exact value overturned:", disagreed)
    print("points given the exact winding number:", rechecked)
    assert rechecked["stanford-bunny.obj"] > 0, "the second pass must be exercised by an open scan"


def test_collinear_rim_edges_make_one_cap_triangle_and_the_same_winding_number():
    """A mesh subdivided by midpoints has straight runs of rim edges: the caps fan each run as one triangle
    (4 subdivided edges per original one, twice subdivided), and their winding number is the unmerged fan's
    up to an integer (the only part the exact sign reads)."""
    import trimesh

    import adf_addon.core.winding_bound as wb

    box = trimesh.creation.box()
    faces = box.faces[2:]  # one square face removed: a rim of 4 edges
    v, f = box.vertices, faces
    for _ in range(2):
        v, f = trimesh.remesh.subdivide(v, f)
    bound = wb.WindingBound(np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64))
    assert len(bound.edges) == 16 and len(bound.rims.cap_faces) == 4
    p = np.random.default_rng(5).uniform(-1.0, 1.0, (5000, 3))
    merged = bound.cap_winding(p)
    unmerged = wb.WindingBound(np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64))
    keep = wb._merge_collinear
    try:
        wb._merge_collinear = lambda vertices, start, stop, rim: (start, stop, rim)
        plain = unmerged.cap_winding(p)
    finally:
        wb._merge_collinear = keep
    assert len(unmerged.rims.cap_faces) == 16
    gap = merged - plain
    assert np.abs(gap - np.rint(gap)).max() < 1e-12
    # A bent rim (not collinear) keeps its edges.
    bent = np.asarray(v, dtype=np.float64).copy()
    on_rim = np.unique(bound.edges)
    midway = on_rim[(np.abs(np.abs(bent[on_rim]) - 0.5) > 1e-9).any(axis=1)][0]  # not one of the 4 corners
    bent[midway] += 0.01 * (bent[midway] - bound.rims.centres[0])
    assert len(wb.WindingBound(bent, np.asarray(f, dtype=np.int64)).rims.cap_faces) > 4
