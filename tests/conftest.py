"""Shared fixtures: real meshes from ../shared/meshes and generated analytic shapes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
SHARED_MESHES = ROOT.parent / "shared" / "meshes"
REAL_MESHES = ("stanford-bunny.obj", "spot.obj", "suzanne.obj", "teapot.obj")


def shared_mesh_path(name: str) -> Path:
    path = SHARED_MESHES / name
    if not path.is_file():
        pytest.fail(f"real test mesh missing: {path} (CI and developers have ../shared/meshes)")
    return path


@pytest.fixture(scope="session")
def real_meshes():
    from adf_addon.core import Mesh

    return {name: Mesh.from_file(shared_mesh_path(name)) for name in REAL_MESHES}


@pytest.fixture(scope="session")
def sphere_mesh():
    """Unit icosphere (163842 vertices) and its tessellation error bound."""
    import trimesh

    from adf_addon.core import Mesh

    tm = trimesh.creation.icosphere(subdivisions=7, radius=1.0)
    mesh = Mesh.from_arrays(tm.vertices, tm.faces)
    # Largest gap between the chord surface and the sphere: 1 - |centroid|, plus margin.
    tess = float(1.0 - np.linalg.norm(tm.triangles_center, axis=1).min())
    return mesh, tess


def require_gl():
    """The headless moderngl context (EGL; Mesa llvmpipe is enough); skips the calling test where none can be made."""
    from adf_addon.gl.context import GLContextError, get_context

    try:
        return get_context()
    except GLContextError as exc:
        pytest.skip(f"no OpenGL context through EGL: {exc}")


def run_benchmark(module: str, *args: str, timeout: float = 300):
    """Run ``python -m <module> <args>`` in the project root (a benchmark's ``--quick``) and assert it exits 0,
    with the end of its stderr as the message; returns the finished process."""
    proc = subprocess.run([sys.executable, "-m", module, *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc


@pytest.fixture(scope="session")
def ctx():
    """The headless moderngl context (EGL); the GL tests are skipped where none can be made."""
    return require_gl()
