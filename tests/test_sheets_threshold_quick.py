"""The sheets and threshold benchmarks' quick modes run end to end; the trade-off report renders the table."""

import json
import subprocess
import sys

from conftest import ROOT


def _run(module, tmp_path):
    proc = subprocess.run([sys.executable, "-m", module, "--quick", "--out", str(tmp_path)], cwd=ROOT,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_threshold_benchmark_quick_and_report(tmp_path):
    from benchmarks.tradeoff.report import threshold_promise

    _run("benchmarks.threshold", tmp_path)
    doc = json.loads((tmp_path / "threshold-quick.json").read_text())
    assert len(doc["rows"]) == 2 and all(r["new"]["cells"] >= r["old"]["cells"] for r in doc["rows"])
    text = "\n".join(threshold_promise(doc))
    assert "## The threshold as a promise" in text and text.count("| sphere |") == 2
    assert "Not measured yet" in "\n".join(threshold_promise(None))


def test_sheets_benchmark_quick(tmp_path):
    _run("benchmarks.sheets", tmp_path)
    doc = json.loads((tmp_path / "sheets-quick.json").read_text())
    disc = {(r["shell"], r["view"]): r["iou"] for r in doc["pictures"]}
    assert disc[("off", "35° above")] < 0.1 < disc[("on (default)", "35° above")]
    assert doc["shared"][0]["mesh"] == "suzanne"
    assert "## Shared meshes" in (tmp_path / "sheets-quick.md").read_text()
