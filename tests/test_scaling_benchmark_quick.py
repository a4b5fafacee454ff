"""The scaling benchmark's quick mode runs end to end: ours and the node on one core and two, ratios from them."""

import json
import subprocess
import sys

from conftest import ROOT


def test_scaling_benchmark_quick(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "benchmarks.scaling", "--quick", "--out", str(tmp_path)],
                          cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-4000:]
    (row,) = json.loads((tmp_path / "scaling-quick.json").read_text())["rows"]
    for key in ("ours_1core", "ours_2core", "node_1core", "node_2core"):
        assert row[key] > 0 and len(row["runs"][key]) == 1
    assert abs(row["ratio_2core"] - row["ours_2core"] / row["node_2core"]) < 1e-12
    assert "one core and two" in (tmp_path / "scaling-quick.md").read_text()
