"""The render benchmark's quick mode runs end to end (so the committed script never rots).

It needs an OpenGL context (EGL; Mesa llvmpipe is enough) and takes about
10-30 s on 2 cores.
"""

import json

import pytest
from conftest import require_gl, run_benchmark

pytestmark = pytest.mark.gl


def test_render_benchmark_quick(tmp_path):
    require_gl()
    run_benchmark("benchmarks.render", "--quick", "--out", str(tmp_path), timeout=300)
    data = json.loads((tmp_path / "render-quick.json").read_text())
    assert data["real_gpu_note"].startswith("real GPU:")
    (row,) = data["rows"]
    fields = row["fields"]
    assert set(fields) == {f"{k}/{lay}" for k in ("global", "boundary", "surface") for lay in ("hash", "grid")} | {
        "dense", "dense/sphere", "surface/grid/sphere"}
    for kind in ("global", "boundary", "surface"):
        h, g = fields[f"{kind}/hash"], fields[f"{kind}/grid"]
        # Same field, same floats: the layout changes the lookup, never the march.
        assert h["mean_iterations"] == g["mean_iterations"] and h["capped_pixels"] == g["capped_pixels"]
        assert h["probes_per_query"] > g["probes_per_query"] >= 1.0
        assert h["frame_seconds"] > 0 and g["frame_seconds"] > 0 and h["hit_pixels"] > 0
    assert fields["dense"]["probes_per_query"] == 0 and fields["dense"]["bytes"] == 4 * 33**3
    # The leaf-aware tracer against the sphere march it replaced: fewer steps, nothing capped, the same image.
    leaf, sphere = fields["surface/grid"], fields["surface/grid/sphere"]
    assert leaf["mean_iterations"] < 0.75 * sphere["mean_iterations"] and leaf["capped_pixels"] == 0
    assert leaf["mean_iterations_silhouette"] < sphere["mean_iterations_silhouette"]
    (cmp,) = row["tracer_vs_sphere"].values()
    assert cmp["cap1024"]["iou"] >= 0.999 and cmp["cap1024"]["field_max_eps"] < 1.5
    assert row["oblique"]["leaf"]["silhouette_iou_mesh"] >= row["oblique"]["sphere"]["silhouette_iou_mesh"]
    assert fields["dense/sphere"]["mean_iterations"] > 0
    pictures = sorted(p.name for p in (tmp_path / "render-quick-pictures").iterdir())
    assert len(pictures) == 6 and all(p.startswith("render-torus-") for p in pictures)
    report = (tmp_path / "render-quick.md").read_text()
    for section in ("Per mesh, kind and level", "Dense 3D texture", "Surface vs boundary", "Pictures",
                    "leaf-aware tracer against the sphere march", "oblique camera"):
        assert section in report
