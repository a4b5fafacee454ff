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
