"""The view-row benchmark's quick mode runs end to end (so the committed script never rots)."""

import json

from conftest import run_benchmark


def test_view_row_benchmark_quick(tmp_path):
    run_benchmark("benchmarks.view_row", "--quick", "--out", str(tmp_path), timeout=900)
    data = json.loads((tmp_path / "view-row-quick.json").read_text())
    ceiling = data["plans"]["varying"]["ceiling"]
    assert ceiling["min_level"] < ceiling["max_level"] == data["plans"]["one_level"]["level"]
    assert data["varying"]["leaves"] < data["one_level"]["leaves"]
    assert 0 < data["stored_fraction"] < 1 and data["varying"]["projected_error"]["points"] > 1000
    # The turned camera: the refined ADF is the fresh build's, from far fewer queries.
    r = data["refine"]
    assert r["same_as_fresh_build"] and r["incremental"] and r["refine_queries"] < r["fresh_queries"] / 2
    for c in data["images"].values():
        assert 0.9 < c["iou"] <= 1.0
    report = (tmp_path / "view-row-quick.md").read_text()
    assert "The issue's figures" in report
    for name in data["pictures"].values():
        assert (tmp_path / name).stat().st_size > 0
