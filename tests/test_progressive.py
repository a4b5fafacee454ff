"""Progressive builds (planning/progressive.py, ``build --progressive``): levels land coarse to fine, the last is
the plain build bit for bit, the coarse ones cost little, stopping keeps what landed, cancelling keeps nothing."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from adf_addon.core import BuildParams, Mesh, SignedDistance, build
from adf_addon.planning.progressive import StopRefining, progressive_build, schedule

ROOT = Path(__file__).resolve().parents[1]
BUNNY = ROOT.parent / "shared" / "meshes" / "stanford-bunny.obj"


@pytest.fixture(scope="module")
def bunny():
    mesh = Mesh.from_file(BUNNY)
    return mesh, SignedDistance(mesh)


def test_schedule():
    assert schedule(8) == [4, 6, 8] and schedule(9) == [4, 6, 8, 9] and schedule(5) == [4, 5]
    assert schedule(4) == [4] and schedule(2) == [2] and schedule(10, first=4, step=3) == [4, 7, 10]


def test_last_level_is_the_plain_build_and_the_coarse_ones_are_cheap(bunny):
    mesh, distance = bunny
    params = BuildParams(kind="surface", max_level=7)
    landed = []
    adf = progressive_build(mesh, params, lambda lv, a, s: landed.append((lv, a, s)), distance=distance)
    plain = build(mesh, params, distance=distance)
    assert [lv for lv, _, _ in landed] == [4, 6, 7]
    assert np.array_equal(adf.leaf_level, plain.leaf_level) and np.array_equal(adf.sample_value, plain.sample_value)
    assert adf is landed[-1][1] and adf.info["progressive"] == {"levels": [4, 6, 7], "landed": 7}
    seconds = [s for _, _, s in landed]
    assert seconds == sorted(seconds)
    # The work the coarse levels add, in exact distance queries (a machine-independent measure of the cost).
    coarse = sum(a.info["exact_queries"] for lv, a, _ in landed[:-1])
    assert coarse <= 0.35 * plain.info["exact_queries"], (coarse, plain.info["exact_queries"])
    leaves = [a.leaf_count for _, a, _ in landed]
    assert leaves == sorted(leaves)


def test_stop_keeps_what_landed_and_cancel_keeps_nothing(bunny):
    mesh, distance = bunny
    params = BuildParams(kind="surface", max_level=8)

    def stop_after_six(level, adf, seconds):
        if level == 6:
            raise StopRefining

    kept = progressive_build(mesh, params, stop_after_six, distance=distance)
    assert kept.info["progressive"]["landed"] == 6 and kept.max_level == 6

    def cancel(level, adf, seconds):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        progressive_build(mesh, params, cancel, distance=distance)


def test_cli_progressive_json_lines(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "adf_addon", "build", "demo:torus", "-o", str(tmp_path / "t.npz"),
                           "--max-level", "7", "--progressive", "--json", "--error-points", "4000"],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    per_level = [json.loads(x) for x in lines[:3]]
    assert [x["level"] for x in per_level] == [4, 6, 7]
    assert all(x["error"]["band_max"] > 0 and x["leaves"] > 0 for x in per_level)
    assert [x["seconds"] for x in per_level] == sorted(x["seconds"] for x in per_level)
    final = json.loads("\n".join(lines[3:]))
    assert final["progressive"] == {"levels": [4, 6, 7], "landed": 7} and final["leaves"] == per_level[-1]["leaves"]
