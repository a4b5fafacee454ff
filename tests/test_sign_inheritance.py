"""Sign inheritance: the winding number's change bound, and ADFs identical to the reference engine's."""

import numpy as np
import pytest

from adf_addon.core import BuildParams, Mesh, SignedDistance, build
from adf_addon.core.tolerance import tol
from adf_addon.core.winding_bound import WindingBound


def _sphere(cut: float | None = None, flip_one: bool = False, subdivisions: int = 4) -> Mesh:
    """Unit icosphere; ``cut``: drop the faces with centroid z above it (a hole); ``flip_one``: misorient a face."""
    import trimesh

    tm = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    faces = tm.faces.copy()
    if cut is not None:
        faces = faces[tm.triangles_center[:, 2] <= cut]
    if flip_one:
        faces[0] = faces[0, ::-1]
    return Mesh.from_arrays(tm.vertices, faces)


def _adversarial() -> dict:
    """Open shapes whose inside/outside boundary runs across holes, next to where queries land."""
    import trimesh

    box = trimesh.creation.box((1.0, 1.0, 1.0))
    top = box.triangles_center[:, 2] > 0.49
    return {
        "sphere-hole": _sphere(cut=0.7),  # a cap removed: w = 1/2 on the hole's disc
        "hemisphere": _sphere(cut=0.0),  # half open: the hole is as large as the mesh
        "sphere-misoriented-face": _sphere(flip_one=True),  # a closed mesh with net boundary
        "open-box": Mesh.from_arrays(box.vertices, box.faces[~top]),
        "one-triangle": Mesh.from_arrays(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]])),
    }


def _exact_w(mesh: Mesh, p: np.ndarray) -> np.ndarray:
    import igl

    return igl.winding_number(mesh.vertices, mesh.faces, np.ascontiguousarray(p, dtype=np.float64))


def test_net_boundary_length():
    closed = _sphere()
    assert WindingBound(closed.vertices, closed.faces).length == 0.0
    hemi = _sphere(cut=0.0)
    wb = WindingBound(hemi.vertices, hemi.faces)
    rim = np.linalg.norm(hemi.vertices[wb.edges[:, 0]] - hemi.vertices[wb.edges[:, 1]], axis=1).sum()
    assert wb.length == pytest.approx(rim) and wb.length > 0.95 * 2 * np.pi  # a zig-zag around the equator
    assert np.all(wb.weights == 1.0) and len(np.unique(wb.edges)) == len(wb.edges)  # one loop
    flipped = _sphere(flip_one=True)
    wf = WindingBound(flipped.vertices, flipped.faces)
    assert len(wf.edges) == 3 and np.all(wf.weights == 2.0)  # each edge used twice the same way


@pytest.mark.parametrize("kind", ["shared", "adversarial"])
def test_change_bound_holds_against_the_exact_winding_number(real_meshes, kind):
    """|w(p) - w(q)| <= bound for p in q's triangle-free ball, exact w, crude and boundary-distance forms."""
    meshes = dict(real_meshes) if kind == "shared" else _adversarial()
    rng = np.random.default_rng(5)
    for name, mesh in meshes.items():
        oracle = SignedDistance(mesh)
        wb = oracle.winding_bound
        lo, hi = mesh.bounds
        extent = float((hi - lo).max())
        q = rng.uniform(lo - 0.2 * extent, hi + 0.2 * extent, (300, 3))
        if kind == "adversarial" and wb.length > 0:
            # Queries right next to the holes: points on the net boundary, nudged off it.
            rim = mesh.vertices[wb.edges[rng.integers(0, len(wb.edges), 300), 0]]
            q = np.concatenate([q, rim + rng.normal(scale=0.02 * extent, size=rim.shape)])
        R = np.abs(oracle.signed(q))
        boundary = wb.boundary_distance(oracle._local(q))
        u = rng.normal(size=q.shape)
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        for frac in (0.3, 0.7, 0.95, 0.999):
            r = frac * R
            p = q + u * r[:, None]
            change = np.abs(_exact_w(mesh, p) - _exact_w(mesh, q))
            tight = wb.change_bound(R, r, boundary)
            crude = wb.change_bound(R, r)
            assert np.all(tight <= crude + 1e-12), name
            assert np.all(change <= tight + 1e-9), (name, frac, float((change - tight).max()))
        # The ball argument itself: a point outside the ball gets no bound.
        assert np.all(np.isinf(wb.change_bound(R, R * 1.01)))


def test_a_hole_next_to_the_query_blocks_inheritance():
    """Across a hole's disc w passes 1/2 without any triangle: the bound must not certify there."""
    mesh = _sphere(cut=0.7)
    oracle = SignedDistance(mesh)
    wb = oracle.winding_bound
    # On the axis, inside just below the hole's plane and outside just above: same ball, opposite signs.
    z_rim = float(mesh.vertices[wb.edges[:, 0], 2].mean())
    q_in, q_out = np.array([[0.0, 0.0, z_rim - 0.05]]), np.array([[0.0, 0.0, z_rim + 0.05]])
    w_in, w_out = _exact_w(mesh, q_in)[0], _exact_w(mesh, q_out)[0]
    assert w_in > 0.5 > w_out  # the hole's disc separates them
    R = float(abs(oracle.signed(q_in)[0]))
    assert R > 0.1  # no triangle nearby: the ball argument alone would inherit
    r = 0.1
    bound = wb.change_bound(np.array([R]), np.array([r]), wb.boundary_distance(oracle._local(q_in)))[0]
    assert bound >= abs(w_in - w_out)
    assert abs(w_in - 0.5) - tol.winding_error_allowance - bound <= tol.winding_error_allowance


def test_certified_radius_inverts_the_bound():
    mesh = _sphere(cut=0.3)
    wb = WindingBound(mesh.vertices, mesh.faces)
    rng = np.random.default_rng(2)
    R = rng.uniform(1e-4, 1.0, 10_000)
    D = R + rng.uniform(0, 1.0, R.shape)
    a = rng.uniform(0.0, 0.4, R.shape)
    reach = wb.certified_radius(R, a, D)
    assert np.all(reach <= R) and np.all(reach >= 0)
    inside = reach * (1 - 1e-9)
    assert np.all(wb.change_bound(R, inside, D) <= a + 1e-12)
    closed = _sphere()
    wc = WindingBound(closed.vertices, closed.faces)
    assert np.array_equal(wc.certified_radius(R, a, D), np.where(a > 0, R, 0.0))


class _Recording(SignedDistance):
    """Records every point whose sign was inherited, with the sign and margin it got."""

    def __init__(self, mesh):
        super().__init__(mesh, sign_inheritance=True)
        self.inherited_points, self.inherited_d, self.inherited_margin = [], [], []

    def signed_and_margin(self, points, inherited=None, progress=None):
        d, margin = super().signed_and_margin(points, inherited, progress)
        if inherited is not None:
            got = inherited != 0
            self.inherited_points.append(np.asarray(points)[got])
            self.inherited_d.append(d[got])
            self.inherited_margin.append(margin[got])
        return d, margin


def _cases(real_meshes):
    return {**real_meshes, **{k: v for k, v in _adversarial().items() if k in ("sphere-hole", "open-box")}}


@pytest.mark.parametrize("kind", ["surface", "boundary"])
def test_adf_identical_to_the_reference_engine_and_inherited_signs_exact(real_meshes, kind):
    """Same leaf levels and bit-identical samples as the reference; every inherited sign is the exact w's."""
    rng = np.random.default_rng(9)
    for name, mesh in _cases(real_meshes).items():
        lo, hi = mesh.bounds
        params = BuildParams(kind=kind, max_level=6, error=6.45e-4 * float((hi - lo).max()))
        reference = build(mesh, params, distance=SignedDistance(mesh, sign_inheritance=False))
        recording = _Recording(mesh)
        adf = build(mesh, params, distance=recording)
        assert np.array_equal(adf.leaf_level, reference.leaf_level), name
        assert np.array_equal(adf.sample_value, reference.sample_value), name
        assert reference.info["sign_inherited"] == 0
        n = adf.info["sign_inherited"]
        # Most signs are inherited (the teapot's open bottom and loose lid keep w away from 0/1 over much of it).
        assert n == sum(len(x) for x in recording.inherited_d), name
        share = 0.5 if name in ("stanford-bunny.obj", "spot.obj") else 0.1
        assert n > share * adf.info["exact_queries"], name
        print(name, kind, f"inherited {n / adf.info['exact_queries']:.0%}")
        assert recording.winding_queries == adf.info["exact_queries"] - n
        pts = np.concatenate(recording.inherited_points)
        d = np.concatenate(recording.inherited_d)
        margin = np.concatenate(recording.inherited_margin).astype(np.float64)
        pick = rng.choice(len(pts), min(1500, len(pts)), replace=False)
        w = _exact_w(mesh, pts[pick])
        assert np.array_equal(d[pick] < 0, w > 0.5), name
        # The certificate is a promise about the exact winding number itself.
        assert np.all(np.abs(w - 0.5) >= np.abs(margin[pick]) - 1e-6), name
        assert np.all(np.abs(margin) > tol.winding_error_allowance)


def test_test_points_are_queried_once_each_with_the_reference_signs():
    """A level's test points shared by neighbouring cells are one query; values equal the reference's."""
    from adf_addon.core import lattice
    from adf_addon.core.sample_cache import TEST_HALF, SampleCache

    mesh = _sphere(cut=0.5, subdivisions=2)
    oracle = SignedDistance(mesh)
    origin, step, L, level = np.full(3, -1.5), 3.0 / 16, 4, 2
    span, half = 1 << (L - level), 1 << (L - level - 1)
    cells = np.stack(np.meshgrid(*[np.arange(4)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    pick = np.random.default_rng(5).random(len(cells)) < 0.6
    coords = cells[pick][np.argsort(lattice.morton_encode(cells[pick]))]  # a level's cells, Morton order
    corners = lattice.corner_lattice(np.full(len(coords), level), coords, L)
    cv, cm = oracle.signed_and_margin(origin + corners.reshape(-1, 3) * step)
    cache = SampleCache(oracle, origin, step, L)
    values, margins = cache.test_points(level, coords, cv.reshape(-1, 8), cm.reshape(-1, 8))
    lat = coords[:, None, :] * span + TEST_HALF[None] * half
    keys = lattice.sample_keys(lat, L).reshape(-1)
    assert cache.queried == len(np.unique(keys)) < keys.size  # shared faces and edges: one query each
    assert cache.inherited > 0
    reference = oracle.signed(origin + lat.reshape(-1, 3) * step)
    assert np.array_equal(values.reshape(-1), reference)  # inherited signs are the reference's
    order = np.argsort(keys, kind="stable")
    same = keys[order][1:] == keys[order][:-1]
    assert np.array_equal(margins.reshape(-1)[order][1:][same], margins.reshape(-1)[order][:-1][same])


def test_computed_margins_are_lower_bounds_of_the_exact_winding_number(real_meshes):
    """A computed margin is |w - 1/2| less the allowance: it must not exceed the exact |w - 1/2|."""
    rng = np.random.default_rng(4)
    cases = {**real_meshes, **_adversarial()}
    for name, mesh in cases.items():
        oracle = SignedDistance(mesh)
        lo, hi = mesh.bounds
        extent = float((hi - lo).max())
        box = rng.uniform(lo - 0.1 * extent, hi + 0.1 * extent, (1500, 3))
        tri = mesh.vertices[mesh.faces[rng.integers(0, len(mesh.faces), 1500)]].mean(axis=1)
        near = tri + rng.normal(scale=0.003 * extent, size=tri.shape)  # where the fast pass errs most
        p = np.concatenate([box, near])
        d, margin = oracle.signed_and_margin(p)
        w = _exact_w(mesh, p)
        assert np.all(np.abs(w - 0.5) >= np.abs(margin.astype(np.float64))), name
        signed = margin != 0
        assert np.array_equal(margin[signed] < 0, d[signed] < 0), name
        assert np.array_equal(d, oracle.signed(p)), name  # signed() is the same path, no inheritance
