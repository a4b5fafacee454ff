"""``python -m adf_addon mesh`` and ``vdb``: JSON keys, files written, one-line errors that create nothing."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT


def run(*args):
    return subprocess.run([sys.executable, "-m", "adf_addon", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)


@pytest.fixture(scope="module")
def sphere_npz(tmp_path_factory):
    out = tmp_path_factory.mktemp("export-cli") / "sphere.npz"
    proc = run("build", "demo:sphere", "-o", out, "--max-level", 6, "--error-points", 0)
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".stl"])
def test_mesh_json(sphere_npz, tmp_path, suffix):
    out = tmp_path / f"m{suffix}"
    proc = run("mesh", sphere_npz, "-o", out, "--json")
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    info = json.loads(proc.stdout)
    assert {"vertices", "faces", "watertight", "iso", "seconds"} <= set(info)
    assert info["watertight"] and info["manifold"] and info["iso"] == 0.0 and info["faces"] > 100
    import trimesh

    tm = trimesh.load(out, process=True, force="mesh")  # merges STL's unshared vertices
    assert len(tm.faces) == info["faces"] and tm.is_watertight
    assert np.allclose(np.linalg.norm(tm.vertices, axis=1), 1.0, atol=0.05)


def test_mesh_iso_cells_offsets_the_shell(sphere_npz, tmp_path):
    info = json.loads(run("mesh", sphere_npz, "-o", tmp_path / "o.ply", "--iso-cells", 2, "--json").stdout)
    assert info["iso_cells"] == pytest.approx(2.0) and info["iso"] == pytest.approx(2 * info["voxel_size"])


def test_vdb_json(sphere_npz, tmp_path):
    out = tmp_path / "s.vdb"
    proc = run("vdb", sphere_npz, "-o", out, "--half-width", 4, "--json")
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr  # (no nanobind leak report at exit)
    info = json.loads(proc.stdout)
    assert {"voxel_size", "active_voxels", "bytes", "seconds"} <= set(info)
    assert info["bytes"] == os.path.getsize(out) and info["active_voxels"] > 0 and info["half_width"] == 4


def _no_output(tmp_path, before):
    assert sorted(os.listdir(tmp_path)) == before


def test_invalid_adf_file(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    for cmd, out in (("mesh", "m.obj"), ("vdb", "v.vdb")):
        proc = run(cmd, bad, "-o", tmp_path / out)
        assert proc.returncode == 2 and proc.stderr.startswith("error:") and "Traceback" not in proc.stderr
        assert proc.stderr.count("\n") == 1, proc.stderr
    _no_output(tmp_path, ["bad.npz"])


def test_iso_outside_range(sphere_npz, tmp_path):
    proc = run("mesh", sphere_npz, "-o", tmp_path / "m.obj", "--iso", 50)
    assert proc.returncode == 2 and "outside the field's range" in proc.stderr
    _no_output(tmp_path, [])


@pytest.mark.parametrize("cmd,name", [("mesh", "missing/m.obj"), ("vdb", "missing/v.vdb"), ("mesh", "m.txt"),
                                      ("vdb", "v.obj")])
def test_bad_output_path(sphere_npz, tmp_path, cmd, name):
    proc = run(cmd, sphere_npz, "-o", tmp_path / name)
    assert proc.returncode == 2 and proc.stderr.startswith("error:"), proc.stderr
    _no_output(tmp_path, [])
