"""The rebuild benchmark's quick mode runs end to end and its report states what it measured."""

import json
import subprocess
import sys

from conftest import ROOT


def test_rebuild_benchmark_quick(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "benchmarks.rebuild", "--quick", "--out", str(tmp_path)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-4000:]
    doc = json.loads((tmp_path / "rebuild-quick.json").read_text())
    (row,) = doc["rows"]
    assert row["identical"] and row["incremental"] and row["moved_vertices"] > 0
    assert 0 < row["resampled_queries"] < 0.2 * row["full_queries"]
    assert row["median_ratio"] == sorted(row["ratios"])[len(row["ratios"]) // 2]
    text = (tmp_path / "rebuild-quick.md").read_text()
    assert "interleaved rounds" in text and "stanford-bunny.obj" in text
