"""libigl and the mesh checks where scipy cannot be imported, as inside the Blender extension (which ships none).

Each check runs in a fresh interpreter whose import system refuses scipy (and
networkx, trimesh's other graph engine), so nothing imported earlier by the
test session can help.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np

from adf_addon.core.components import connected_labels, connected_labels_numpy

ROOT = Path(__file__).resolve().parents[1]
NO_SCIPY = """
import importlib.abc, sys
class Refuse(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("scipy", "networkx"):
            raise ImportError(f"refused {name}")
sys.meta_path.insert(0, Refuse())
"""


def _run(body: str) -> str:
    proc = subprocess.run([sys.executable, "-c", NO_SCIPY + body], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-4000:]
    return proc.stdout


def test_signed_distance_and_winding_without_scipy():
    out = _run("""
import numpy as np, trimesh
from adf_addon.core.mesh import Mesh
from adf_addon.core.distance import SignedDistance
tm = trimesh.creation.icosphere(3)
sd = SignedDistance(Mesh(np.asarray(tm.vertices, float), np.asarray(tm.faces, np.int64), {}))
p = np.array([[0.0, 0, 0], [2.0, 0, 0], [0.5, 0, 0]])
print(np.round(sd.unsigned(p), 2).tolist(), np.round(sd.winding_number(p), 1).tolist())  # plain floats on numpy 1 and 2
print(sorted(m for m in sys.modules if m.split(".")[0] == "scipy"))
""")
    assert out.splitlines() == ["[1.0, 1.0, 0.5] [1.0, 0.0, 1.0]", "[]"], out


def test_mesh_check_without_scipy_matches():
    code = """
import numpy as np, trimesh
from adf_addon.export.mesh_check import check_mesh
a = trimesh.creation.icosphere(2)
b = trimesh.creation.box()
b.apply_translation((3, 0, 0))
m = trimesh.util.concatenate([a, b])
print(sorted(check_mesh(m.vertices, m.faces).items()))
"""
    from adf_addon.export.mesh_check import check_mesh  # noqa: F401 - the same code with scipy, in this process
    with_scipy = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                                timeout=300)
    assert with_scipy.returncode == 0, with_scipy.stderr[-4000:]
    without = _run(code)
    assert without == with_scipy.stdout and "('components', 2)" in without, (without, with_scipy.stdout)


def test_connected_labels_numpy_equals_scipy():
    rng = np.random.default_rng(7)
    for n, e in [(1, 0), (10, 0), (1000, 500), (5000, 20000), (50000, 30000)]:
        a, b = rng.integers(0, n, e), rng.integers(0, n, e)
        assert np.array_equal(connected_labels(n, a, b), connected_labels_numpy(n, a, b)), (n, e)
    perm = rng.permutation(200_000)  # one long path in shuffled order: the many-rounds case
    labels = connected_labels_numpy(len(perm), perm[:-1], perm[1:])
    assert np.all(labels == 0)
