"""The core benchmark's quick mode runs end to end (so the committed script never rots)."""

import json
import subprocess
import sys

from conftest import ROOT


def test_core_benchmark_quick(tmp_path):
    proc = subprocess.run(
        # This tree as its own baseline: exercises the before/after round-robin of the speed section.
        [sys.executable, "-m", "benchmarks.core", "--quick", "--out", str(tmp_path), "--baseline", str(ROOT),
         "--baseline-label", "this tree"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = json.loads((tmp_path / "core-quick.json").read_text())
    kinds = {r["kind"] for r in data["rows"]}
    assert kinds == {"global", "boundary", "surface"}
    assert all(r["bytes_total"] > 0 and r["build_wall_seconds"] > 0 for r in data["rows"])
    peer = data["blender_mesh_to_sdf_grid"][0]
    assert peer["seconds"] > 0 and 0 <= peer["area_ratio"] < 0.5  # the open bunny defeats OpenVDB's sign
    report = (tmp_path / "core-quick.md").read_text()
    assert "Surface vs boundary cells" in report and "Mesh to SDF Grid" in report
    # The speed section: both engines, the node, and a phase breakdown that adds up to the build.
    (entry,) = data["speed"]
    assert entry["node_seconds"] > 0 and entry["inherit"]["sign_inherited"] > 0
    assert entry["reference"]["sign_inherited"] == 0 and entry["reference"]["winding_queries"] > 0
    assert entry["inherit"]["exact_queries"] == entry["reference"]["exact_queries"]
    assert entry["inherit"]["leaves"] == entry["reference"]["leaves"]
    assert all(v is not None and v >= 0 for v in entry["inherit"]["phases"].values())
    assert entry["baseline_same_octree"] and entry["baseline"]["exact_queries"] == entry["inherit"]["exact_queries"]
    assert "where the time goes" in report and "*before* (the builder at this tree)" in report
    # The floors no engine can change: taking parts away can only lower the ratio, in this order.
    from benchmarks.core.speed import floors

    f = floors(entry)
    assert 0.0 < f["free_engine"] < f["samples_only"] < entry["inherit"]["ratio"]
    assert 0.0 < f["stored_fraction"] < 1.0
    for key in ("engine_speedup_needed", "engine_speedup_needed_numpy_halved", "unsigned_speedup_needed_numpy_free"):
        assert f[key] is None or f[key] > 0.0
    assert "What no exact-distance engine can change" in report
