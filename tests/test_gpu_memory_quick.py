"""The GPU memory benchmark's quick mode runs end to end (so the committed script never rots).

It needs an OpenGL context (EGL; Mesa llvmpipe is enough) and bpy (its .blend part), and takes
about 30-60 s on 2 cores.
"""

import json

import pytest
from conftest import require_gl, run_benchmark

pytestmark = pytest.mark.gl


def test_gpu_memory_benchmark_quick(tmp_path):
    require_gl()
    run_benchmark("benchmarks.gpu_memory", "--quick", "--out", str(tmp_path), timeout=600)
    data = json.loads((tmp_path / "gpu-memory.json").read_text())
    (row,) = data["meshes"]
    assert set(row["bytes"]) == {"hash", "grid", "brick", "brick-f32"}
    # The shared 16-bit samples are the smallest layout, the float32 bricks between it and the old ones.
    per_leaf = {k: v["per_leaf"] for k, v in row["bytes"].items()}
    assert per_leaf["brick"] < per_leaf["brick-f32"] < per_leaf["hash"]
    assert row["error"]["within_bound"] and row["error"]["max_cells"] <= row["error"]["bound_max_cells"]
    for key, views in row["frames"].items():
        for v in views.values():
            assert v["frame_seconds"] > 0 and v["hit_pixels"] > 0
            assert v["vs_grid"]["iou"] > 0.99, key
    assert row["frames"]["brick-f32"]["iso"]["vs_grid"]["iou"] == 1.0  # same float32 corners: same picture
    # The trade-off peers are priced from the committed sweep; the .blend part ran in bpy and reopened.
    # (at L <= 8; at L = 9 the brick layout's 128^3 index grid can outweigh the grid layout's)
    assert all(p["brick_bytes"] < p["grid_bytes"] for p in data["peers"] if p["level"] <= 8)
    blend = {b["layout"]: b for b in data["blend"]}
    assert blend["brick"]["file_bytes"] < blend["hash"]["file_bytes"]
    assert all(b["reopened_identical"] and b["packed_at_draw_after_reopen"] == 0 for b in blend.values())
    report = (tmp_path / "gpu-memory.md").read_text()
    assert "## Against OpenVDB at equal band error" in report and "brick, 16-bit (default)" in report


def test_gpu_memory_normals_quick(tmp_path):
    require_gl()
    run_benchmark("benchmarks.gpu_memory.normals", "--quick", "--out", str(tmp_path), timeout=600)
    data = json.loads((tmp_path / "gpu-memory-normals.json").read_text())
    fields = data["fields"]
    assert set(fields) == {"grid-rgb8", "brick-oct16", "hash-float"}
    # oct16 costs a fraction of rgb8's bytes and stays within a degree or so of the float normals.
    assert fields["brick-oct16"]["normal_bytes_per_leaf"] < fields["grid-rgb8"]["normal_bytes_per_leaf"] / 2
    for v in fields["brick-oct16"]["views"].values():
        assert v["frame_seconds"] > 0 and v["angle_deg_vs_float"]["p99"] < 2.0
