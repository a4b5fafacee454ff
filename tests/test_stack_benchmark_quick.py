"""The live stack benchmark's quick mode runs end to end and its report holds what it measured."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_stack_benchmark_quick(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "benchmarks.stack", "--quick", "--out", str(tmp_path)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-4000:]
    doc = json.loads((tmp_path / "stack-quick.json").read_text())
    assert [s["operands"] for s in doc["scenes"]] == [1, 2, 4]
    for scene in doc["scenes"]:
        assert scene["bake_leaves"] > 0
        assert scene["operands"] == 1 or (tmp_path / scene["picture"]).stat().st_size > 0
        for row in scene["rows"]:
            assert row["stack_ms"] > 0 and row["bake_ms"] > 0
            assert row["ratio_to_bake"] == row["stack_ms"] / row["bake_ms"]
            assert row["no_cone_ms"] > 0 and row["cone_same_hits"]  # the cone pass changes no hit
            assert row["iou"] >= 0.98  # level 6: the 0.995 is measured at level 8 in the report
    text = (tmp_path / "stack-quick.md").read_text()
    assert "| stack / bake |" in text and "4 operands, frame time against one ADF's" in text
