"""The cracks study's quick case runs end to end, and the project's tracer opens no crack in its views.

The views are chosen with the sphere march the project traced with before issue 15 (every pixel hit,
no ray starting inside), so a pixel the leaf-aware tracer leaves empty there would be a new crack.
About 20-40 s on 2 cores (it builds the ADF and its three remedies).
"""

import json

import pytest
from conftest import require_gl, run_benchmark

pytestmark = pytest.mark.gl


def test_cracks_quick_no_new_cracks(tmp_path):
    require_gl()
    run_benchmark("benchmarks.cracks", "--quick", "--out", str(tmp_path), timeout=600)
    (case,) = json.loads((tmp_path / "cracks-quick.json").read_text())["cases"]
    assert case["views"] >= 2
    for label, entry in case["remedies"].items():
        assert entry["bracket"]["empty"] == 0 and entry["bracket"]["capped"] == 0, label
    for row in case["eps_sweep"]:
        assert row["bracket"]["empty"] == 0, row["eps_cells"]
    # A C0 field has no crack to draw a wall at.
    assert case["remedies"]["(c) constrain T-junctions"]["bracket"]["walls"] == 0
