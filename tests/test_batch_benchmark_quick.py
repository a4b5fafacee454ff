"""The batch benchmark's quick mode runs end to end: identical objects are built once, with the same samples."""

import json
import subprocess
import sys

from conftest import ROOT


def test_batch_benchmark_quick(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "benchmarks.batch", "--quick", "--out", str(tmp_path)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-4000:]
    result = json.loads((tmp_path / "batch-quick.json").read_text())["result"]
    assert result["objects"] == 4 and result["builds_after"] == 2 and result["identical"]
    assert len(result["ratios"]) == 1 and result["median_ratio"] == result["ratios"][0]
    assert "Suzannes" in (tmp_path / "batch-quick.md").read_text()
