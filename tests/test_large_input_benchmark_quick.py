"""The large-input benchmark's quick mode runs end to end: a subdivided mesh, our build and the node, one ratio."""

import json
import subprocess
import sys

from conftest import ROOT


def test_large_input_benchmark_quick(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "benchmarks.large_input", "--quick", "--out", str(tmp_path)],
                          cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-4000:]
    doc = json.loads((tmp_path / "large-input-quick.json").read_text())
    assert doc["faces"] == 4 * 968 and doc["level"] == 5  # Suzanne's 968 triangles, subdivided once
    ours, node = doc["medians"]["ours"], doc["medians"]["node"]
    assert ours["seconds"] > 0 and node["seconds"] > 0 and ours["leaves"] > 0 and ours["peak_build_mb"] >= 0
    assert abs(doc["ratio"] - ours["seconds"] / node["seconds"]) < 1e-12
    assert "subdivided 1×" in (tmp_path / "large-input-quick.md").read_text()
