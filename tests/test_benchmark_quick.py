"""The core benchmark's quick mode runs end to end (so the committed script never rots)."""

import json
import subprocess
import sys

from conftest import ROOT


def test_core_benchmark_quick(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks.core", "--quick", "--out", str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = json.loads((tmp_path / "core-quick.json").read_text())
    kinds = {r["kind"] for r in data["rows"]}
    assert kinds == {"global", "boundary", "surface"}
    assert all(r["bytes_total"] > 0 and r["build_wall_seconds"] > 0 for r in data["rows"])
    peer = data["blender_mesh_to_sdf_grid"][0]
    assert peer["seconds"] > 0 and 0 <= peer["area_ratio"] < 0.5  # the open bunny defeats OpenVDB's sign
    report = (tmp_path / "core-quick.md").read_text()
    assert "Surface vs boundary cells" in report and "Mesh to SDF Grid" in report
