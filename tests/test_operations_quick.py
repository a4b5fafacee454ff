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
    rows = {r["scene"]: r for r in doc["rows"]}
    row = rows["smooth union of two tori (blend 0.15)"]
    assert row["leaves"] > 0 and row["error_vs_reference"] > 0 and len(row["operands_own_error"]) == 2
    assert row["bound"] == row["threshold"] + max(row["operands_own_error"])
    assert row["met"] == (row["error_vs_reference"] <= row["bound"])
    assert doc["bunny_build_seconds"] > 0 and row["bake_seconds"] > 0
    # Blender's nodes measured at the same points: a fillet (the count closest to the reference) for the blend.
    assert row["node"]["operation"] == "fillet" and len(row["node_tried"]) == 4
    for r in doc["rows"]:
        node = r["node"]
        error = node["error"]
        assert node["seconds"] > 0 and error["mem_bytes"] > 0 and 0 < error["rms"] <= error["max"]
        assert (tmp_path / r["picture"]).stat().st_size > 0
    # Closed operands against the Exact boolean: three views each, IoU near 1 even at level 5.
    for name in ("sphere ∪ torus (closed)", "cube − cylinder (closed)"):
        views = rows[name]["exact_boolean"]["views"]
        assert len(views) == 3 and all(0.98 < v["iou"] <= 1.0 for v in views), views
    wall = rows["torus shell, 2 % inward"]["wall"]
    assert wall["outer_vertices"] > 100 and wall["inner_vertices"] > 100 and wall["wall_min"] > 0
    text = (tmp_path / "operations-quick.md").read_text()
    for section in ("smooth union of two tori", "SDF Grid Boolean", "Exact mesh boolean", "wall thickness"):
        assert section in text, section
