"""The outputs benchmark's quick mode runs end to end (so the committed script never rots)."""

import json
import subprocess
import sys

from conftest import ROOT


def test_outputs_benchmark_quick(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "benchmarks.outputs", "--quick", "--out", str(tmp_path)],
                          cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    doc = json.loads((tmp_path / "outputs-quick.json").read_text())
    (row,) = doc["rows"]
    assert row["mesh"] == "spot" and all(r["watertight"] and r["manifold"] for r in row["ours"])
    assert row["ours"][1]["triangles"] < row["blender"]["voxel_remesh"]["triangles"]
    assert row["ours"][1]["in_to_out"]["within_1.5"] >= 0.995
    assert row["blender"]["our_volume"]["loaded"] and row["blender"]["our_volume"]["grids"] == ["surface"]
    assert row["vdb"]["level0_vertices_within_1_voxel"]["within"] >= 0.99
    report = (tmp_path / "outputs-quick.md").read_text()
    assert "Voxel Remesh" in report and "Mesh to SDF Grid" in report and "**no**" not in report
    assert (tmp_path / "outputs-spot.png").stat().st_size > 10_000
