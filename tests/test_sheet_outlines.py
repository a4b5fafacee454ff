"""The outline measurement behind issue 26's figures (benchmarks/sheets/outlines.py): shapes, rim metric, quick run."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from benchmarks.sheets import outlines

ROOT = Path(__file__).resolve().parents[1]


def test_outline_shapes_are_flat_and_open():
    for name, make in outlines.OUTLINES.items():
        mesh = make()
        edges = outlines.boundary_edges(mesh)
        assert len(edges) >= 4, name
        if name != "Blender Plane, rotation (0.4, 0.2, 0) applied":
            assert np.all(mesh.vertices[:, 2] == 0.0), name
    assert len(outlines.boundary_edges(outlines.star())) == 10
    assert len(outlines.boundary_edges(outlines.strip(segments=20))) == 2 * 20 + 2
    lo, hi = outlines.strip().bounds
    assert np.isclose((hi - lo)[0] / (hi - lo)[1], 20.0)


def test_distance_to_segments_exact():
    seg = np.array([[[0.0, 0, 0], [1.0, 0, 0]], [[0.0, 2, 0], [0.0, 3, 0]]])
    p = np.array([[0.5, 0.5, 0.0], [2.0, 0.0, 0.0], [0.0, 2.5, 1.0], [-3.0, 0.0, 4.0]])
    d = outlines.distance_to_segments(p, seg, chunk=2)
    assert np.allclose(d, [0.5, 1.0, 1.0, 5.0])


def test_rim_pixels_of_a_square():
    hit = np.zeros((9, 9), bool)
    hit[2:7, 2:7] = True
    rim = outlines.rim_pixels(hit)
    assert rim.sum() == 16 and not rim[3:6, 3:6].any() and rim[2, 2] and rim[6, 4]
    full = np.ones((4, 4), bool)  # where a shape leaves the frame the border is no outline ...
    assert outlines.rim_pixels(full).sum() == 0
    assert outlines.rim_pixels(full, border=True).sum() == 12  # ... unless asked to count it


@pytest.mark.gl
def test_outlines_quick(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "benchmarks.sheets.outlines", "--quick", "--out", str(tmp_path)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-4000:]
    doc = json.loads((tmp_path / "sheet-outlines-quick.json").read_text())
    (row,) = doc["rows"]
    # At z = 0 the star lies on the domain's centre plane, a lattice plane of every level: no sheet leaves.
    assert row["mesh"] == "5-pointed star" and row["leaves"] > 0 and row["sheet_leaves"] == 0
    # Rim leaves hold the outline (core/rims.py): the traced star is the rasterised one, no holes, and looked at
    # closely its outline lies where the mesh's does, to the quarter cell (measured: 0.02).
    assert row["rim_leaves"] > 0 and row["iou"] >= row["iou_bar"] == 0.99 and row["hole_pixels"] == 0, row
    assert row["zoom_rim_pixels"] > 500 and row["zoom_rim_max_cells"] <= 0.25, row
    assert row["zoom_outline_max_cells"] <= 0.25, row
    # The full frame's rim pixels lie within about a pixel of the outline (a pixel is most of a cell at level 8).
    assert 0.0 <= row["rim_median_cells"] <= row["rim_max_cells"] < 1.0, row
    assert "| 5-pointed star |" in (tmp_path / "sheet-outlines-quick.md").read_text()
