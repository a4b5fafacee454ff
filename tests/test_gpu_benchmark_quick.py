"""The GPU benchmark's quick mode runs end to end on llvmpipe, and its report pairs a GPU run with the reference.

No GPU is needed: the quick run is the llvmpipe reference of a tiny plan; a GPU run is stood in for by
the same document with another renderer and other frame times, which is all the report reads.
"""

import copy
import json

import pytest
from conftest import require_gl, run_benchmark

pytestmark = pytest.mark.gl


def _run(*args):
    run_benchmark("benchmarks.gpu", *args, timeout=300)


def test_gpu_benchmark_quick_and_report_pairing(tmp_path):
    require_gl()
    _run("--quick", "--out", str(tmp_path))
    ref = json.loads((tmp_path / "gpu-quick-llvmpipe.json").read_text())
    assert ref["software"] and "llvmpipe" in ref["gl"]["renderer"].lower()
    assert (ref["plan"]["width"], ref["plan"]["height"]) == (192, 108)
    (row,) = ref["rows"]
    assert set(row["fields"]) == {"surface/hash", "surface/grid", "surface/grid/sphere", "boundary/hash",
                                  "boundary/grid"}
    for e in row["fields"].values():
        assert e["frame_seconds"] > 0 and e["hit_pixels"] > 0 and e["gpu_bytes"] > 0
    # Same ADF, same field: the layout never changes the march; the leaf-aware tracer takes fewer steps.
    f = row["fields"]
    assert f["surface/hash"]["mean_iterations"] == f["surface/grid"]["mean_iterations"]
    assert f["surface/grid"]["mean_iterations"] < f["surface/grid/sphere"]["mean_iterations"]
    assert "No GPU run yet" in (tmp_path / "gpu-quick.md").read_text()

    # A GPU run of the same work (same fingerprint), frames 40x faster: the report forms the ratio.
    gpu = copy.deepcopy(ref)
    gpu.update(software=False, gl={"renderer": "NVIDIA H100 PCIe/PCIe/SSE2", "version": "4.6.0 NVIDIA 550.54",
                                   "vendor": "NVIDIA Corporation"},
               nvidia_smi={"name": "NVIDIA H100 PCIe", "driver": "550.54", "memory": "81559 MiB"})
    for e in gpu["rows"][0]["fields"].values():
        e["frame_seconds"] /= 40.0
        e["frame_seconds_all"] = None
        for v in e["views"].values():
            v["frame_seconds_all"] = [t / 40.0 for t in v["frame_seconds_all"]]
    (tmp_path / "gpu-quick-run.json").write_text(json.dumps(gpu))
    _run("--quick", "--report-only", "--out", str(tmp_path))
    md = (tmp_path / "gpu-quick.md").read_text()
    assert "No GPU run yet" not in md and "driver 550.54" in md and "NVIDIA H100 PCIe" in md
    table = [line for line in md.splitlines() if line.startswith("| torus | surface | 5 |")]
    assert len(table) == 3 and all(line.rstrip().endswith("| 40× |") for line in table)

    # Different shaders or ADFs: no ratio.
    gpu["fingerprint"] = "0" * 16
    (tmp_path / "gpu-quick-run.json").write_text(json.dumps(gpu))
    _run("--quick", "--report-only", "--out", str(tmp_path))
    md = (tmp_path / "gpu-quick.md").read_text()
    assert "different shaders or ADFs" in md and "| 40× |" not in md
