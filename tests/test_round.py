"""Rounding (``fields/round.py``): out by a radius and back in — gaps and creases fill, convex parts stay."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from adf_addon.core import BuildParams, Mesh, build, storage
from adf_addon.core.errors import ParameterError
from adf_addon.fields import Operand, bake, combine, round_off

ROOT = Path(__file__).resolve().parents[1]
LEVEL = 6


@pytest.fixture(scope="module")
def two_spheres():
    tm = trimesh.creation.icosphere(4, 1.0)
    sphere = build(Mesh.from_arrays(tm.vertices, tm.faces), BuildParams(max_level=LEVEL))
    moved = np.eye(4)
    moved[:3, 3] = (2.2, 0.0, 0.0)  # a gap of 0.2 between them
    return sphere, combine("union", [Operand(sphere), Operand(sphere, moved)])


def test_round_bridges_the_gap_and_keeps_convex_parts(two_spheres):
    sphere, union = two_spheres
    rounded = round_off(union, 0.3, max_level=LEVEL)
    gap, neck = np.array([[1.1, 0.0, 0.0]]), np.array([[1.1, 0.3, 0.0]])
    assert union.signed(gap)[0] > 0.09 and rounded.signed(gap)[0] < -0.3  # filled: now well inside
    assert union.signed(neck)[0] > 0.0 > rounded.signed(neck)[0]
    # Far from the gap the surface stays where it was, within a fraction of the coarser ADF's finest cell.
    directions = trimesh.creation.icosphere(2).vertices
    far = directions[directions[:, 0] < -0.3]
    for centre in ((0.0, 0.0, 0.0), (2.2, 0.0, 0.0)):
        points = far * np.array([1.0, 1.0, 1.0]) * (1 if centre[0] == 0 else -1) + centre
        assert np.abs(rounded.signed(points)).max() < 0.5 * sphere.finest_cell * 2.0
    assert rounded.description()["operation"] == "round" and rounded.description()["radius"] == 0.3
    baked = bake(rounded, max_level=LEVEL)
    assert baked.info["error_vs_field"]["max"] < 2 * baked.finest_cell


def test_round_checks_its_radius(two_spheres):
    _, union = two_spheres
    for radius, message in ((0.0, "must be positive"), (-0.1, "must be positive"), (3.0, "half the object"),
                            (float("nan"), "finite")):
        with pytest.raises(ParameterError, match=message):
            round_off(union, radius)
    with pytest.raises(ParameterError, match="needs a field"):
        round_off("sphere.npz", 0.1)


def test_cli_round(tmp_path, two_spheres):
    sphere, _ = two_spheres
    storage.save(sphere, tmp_path / "a.npz")

    def run(*args):
        return subprocess.run([sys.executable, "-m", "adf_addon", *args], cwd=ROOT, capture_output=True, text=True,
                              timeout=300)

    proc = run("round", str(tmp_path / "a.npz"), "0.05", "-o", str(tmp_path / "out.npz"), "--json")
    assert proc.returncode == 0, proc.stderr[-2000:]
    stats = json.loads(proc.stdout)
    assert stats["bake"]["field"]["operation"] == "round" and stats["error_vs_field"]["points"] > 1000
    assert storage.load(tmp_path / "out.npz").leaf_count == stats["leaves"]
    out = tmp_path / "never.npz"
    proc = run("round", str(tmp_path / "a.npz"), "0", "-o", str(out))
    assert proc.returncode == 2 and proc.stderr.startswith("error: ") and len(proc.stderr.splitlines()) == 1
    assert not out.exists()
