"""The scene benchmark's quick mode runs end to end (so the committed script never rots)."""

import json
import subprocess
import sys

from conftest import ROOT


def test_scene_benchmark_quick(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks.scene", "--quick", "--out", str(tmp_path)],
        cwd=ROOT, capture_output=True, text=True, timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = json.loads((tmp_path / "scene-quick.json").read_text())
    rows = data["view"]["rows"]
    assert [r["name"] for r in rows] == [f"suzanne-{d:g}" for d in data["distances"]]
    levels = [r["max_level"] for r in rows]
    assert all(a >= b for a, b in zip(levels, levels[1:], strict=False)) and levels[0] > levels[-1], levels
    assert set(data["skipped"]) == {"behind", "outside"}
    assert all(r["measured_pixel_error"] <= 1.5 for r in rows), rows
    # The ADFs' own packs (the stored default's fixed grid index is reported apart, see scene.md).
    assert data["view"]["gpu_fraction_of_nearest_hash"] <= 0.4
    assert 0 < data["view"]["gpu_fraction_of_nearest"] <= 1.0
    assert data["stored_layout"] in ("auto", "brick", "grid", "hash_opt", "hash")
    assert data["budget"]["fits"] and data["budget"]["relaxed"]
    assert data["budget"]["predicted_gpu_bytes"] <= data["budget"]["budget_bytes"]
    for c in data["images"].values():
        assert 0.0 < c["iou"] <= 1.0 and c["pixels_a"] > 0
    report = (tmp_path / "scene-quick.md").read_text()
    assert "The issue's figures" in report and "silhouette IoU" in report
    for name in data["pictures"].values():
        assert (tmp_path / name).stat().st_size > 0
