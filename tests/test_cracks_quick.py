"""The cracks study's quick case runs end to end, and the project's tracer opens no crack in its views.

The views are chosen with the sphere march the project traced with before issue 15 (every pixel hit,
no ray starting inside), so a pixel the leaf-aware tracer leaves empty there would be a new crack.
About 20-40 s on 2 cores (it builds the ADF and its three remedies).
"""

import json
import subprocess
import sys

import pytest
from conftest import ROOT

pytestmark = pytest.mark.gl


def test_cracks_quick_no_new_cracks(tmp_path):
    from adf_addon.gl.context import GLContextError, get_context

    try:
        get_context()
    except GLContextError as exc:
        pytest.skip(f"no OpenGL context through EGL: {exc}")
    proc = subprocess.run([sys.executable, "-m", "benchmarks.cracks", "--quick", "--out", str(tmp_path)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (case,) = json.loads((tmp_path / "cracks-quick.json").read_text())["cases"]
    assert case["views"] >= 2
    for label, entry in case["remedies"].items():
        assert entry["bracket"]["empty"] == 0 and entry["bracket"]["capped"] == 0, label
    for row in case["eps_sweep"]:
        assert row["bracket"]["empty"] == 0, row["eps_cells"]
    # A C0 field has no crack to draw a wall at.
    assert case["remedies"]["(c) constrain T-junctions"]["bracket"]["walls"] == 0
