"""The trade-off benchmark's quick mode runs end to end, so the committed script never rots.

It sweeps two meshes (suzanne, sphere) x 3 kinds x levels 5-6 at one threshold,
with the dense-grid and Blender peers, renders through the headless GL
renderer (llvmpipe), and writes rows, plots and the report into a tmp dir.
"""

import json
import math
import subprocess
import sys

import pytest
from conftest import ROOT

pytestmark = [pytest.mark.slow, pytest.mark.gl, pytest.mark.blender]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tradeoff")
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks.tradeoff", "--quick", "--out", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, json.loads((out / "tradeoff-quick.json").read_text())


def test_rows_are_complete_and_sane(quick_run):
    _, data = quick_run
    assert data["quick"] and data["complete"]
    assert data["git"] and data["machine"]["cpus"] >= 1 and data["versions"]["numpy"]
    rows = data["rows"]
    assert {r["kind"] for r in rows} == {"global", "boundary", "surface"}
    assert {r["name"] for r in rows} == {"suzanne", "sphere"}
    for r in rows:
        assert r["build_wall_seconds"] > 0 and r["peak_build_mb"] >= 0
        assert r["bytes"]["total"] == r["bytes_total"] > 0
        assert r["gpu"]["grid"]["bytes"]["total"] > 0 and r["gpu"]["hash"]["bytes"]["adf_hash"] > 0
        assert set(r["seconds"]) >= {"distance_tree", "distance_queries", "subdivision", "assemble"}
        for region in ("band", "box", "surface"):
            e = r["error"][region]
            assert 0 <= e["rms"] <= e["p99"] <= e["max"] and math.isfinite(e["max"])
        image = r["render"]["image"]
        assert 0.9 < image["silhouette_iou"] <= 1.0
        assert image["depth_error_mean"] >= 0 and 0 <= image["normal_gradient_vertex_mean_deg"] < 30
        for trace in ("trace", "trace_hash"):
            t = r["render"][trace]
            assert t["frame_seconds"] > 0 and 1 <= t["mean_iterations"] <= t["max_iterations"] <= 64
            assert t["probes_per_query"] >= 1
        assert r["render"]["gl"]["renderer"]
    # Surface ADFs report their largest |e|/|d| off the surface cells (the seed's bound is 0.1; the
    # report shows how often the 19-point estimate lets coarse cells exceed it).
    assert all(0 < r["error"]["relative_max"] < 1 for r in rows if r["kind"] == "surface")


def test_peers_and_model_check(quick_run):
    _, data = quick_run
    dense = data["dense"]
    assert {d["name"] for d in dense} == {"suzanne", "sphere"}
    for d in dense:
        assert d["bytes_total"] == 4 * ((1 << d["max_level"]) + 1) ** 3
        assert d["render"]["trace"]["frame_seconds"] > 0 and d["render"]["image"]["silhouette_iou"] > 0.9
    blender = data["blender"]
    assert {(p["name"], p["level"]) for p in blender} == {(n, lv) for n in ("suzanne", "sphere") for lv in (5, 6)}
    assert all(p["seconds"] > 0 and p["active_voxels"] > 0 for p in blender)
    sphere = [p for p in blender if p["name"] == "sphere"]
    assert all(0.9 < p["area_ratio"] < 1.1 for p in sphere)  # closed: OpenVDB meshes it fully
    for m in data["model"].values():
        assert m["rows"] and set(m["suggestions"]) == {"preview", "0.1% of size", "0.01% of size"}
    # Both field peers at every level, their grids measured against the exact field like our rows.
    peers = data["field_peers"]
    assert {(p["name"], p["peer"], p["level"]) for p in peers} == {
        (n, peer, lv) for n in ("suzanne", "sphere") for peer in ("mesh_to_sdf_grid", "openvdb") for lv in (5, 6)}
    for p in peers:
        band = p["error"]["band"]
        assert p["seconds"] > 0 and band["points"] > 1000 and 0 < band["rms"] <= band["max"]
        # A grid at the voxel size of level L is accurate to about a voxel on the closed sphere.
        if p["name"] == "sphere":
            assert band["max"] < 2 * p["voxel_size"]


def test_plots_and_report_exist(quick_run):
    from PIL import Image

    out, _ = quick_run
    for metric in ("memory", "build", "frame"):
        png = out / f"tradeoff-quick-{metric}.png"
        with Image.open(png) as im:
            assert im.size[0] > 300 and im.size[1] > 200
    report = (out / "tradeoff-quick.md").read_text()
    for section in ("Which settings should I pick?", "seed's two claims", "dense float32 grid",
                    "Mesh to SDF Grid", "Who is faster at the same accuracy", "Model check", "All configurations"):
        assert section in report, section
    for metric in ("memory", "build", "frame"):
        assert f"tradeoff-quick-{metric}.png" in report
