"""The operations benchmark's quick mode runs end to end and its report says what it measured."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_operations_benchmark_quick(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "benchmarks.operations", "--quick", "--out", str(tmp_path)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-4000:]
    doc = json.loads((tmp_path / "operations-quick.json").read_text())
    (row,) = doc["rows"]
    assert row["leaves"] > 0 and row["error_vs_reference"] > 0 and len(row["operands_own_error"]) == 2
    assert row["bound"] == row["threshold"] + max(row["operands_own_error"])
    assert row["met"] == (row["error_vs_reference"] <= row["bound"])
    assert doc["bunny_build_seconds"] > 0 and row["bake_seconds"] > 0
    text = (tmp_path / "operations-quick.md").read_text()
    assert "smooth union of two tori" in text and "Not measured yet" in text
