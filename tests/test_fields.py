"""Field operations on ADFs (adf_addon/fields): values, Lipschitz bound, bad input, bakes against exact fields, CLI."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from adf_addon.core import BuildParams, Mesh, SignedDistance, build, storage
from adf_addon.core.errors import ParameterError
from adf_addon.fields import Operand, bake, combine, morph, offset, shell
from adf_addon.fields.bake import error_vs_field
from adf_addon.fields.boolean import smooth_min
from adf_addon.fields.field import Field

ROOT = Path(__file__).resolve().parents[1]
LEVEL = 6
C1, R1 = np.zeros(3), 0.5
C2, R2 = np.array([0.5, 0.1, 0.05]), 0.4


class Exact(Field):
    """A mesh's exact signed distance as a field (the reference the bakes are measured against)."""

    def __init__(self, distance: SignedDistance, box):
        self.distance, self.box = distance, box

    def signed(self, points):
        return self.distance.signed(np.asarray(points, dtype=np.float64))

    def bounds(self):
        return self.box

    def description(self):
        return {"exact": True}


def _sphere(centre, radius):
    tm = trimesh.creation.icosphere(subdivisions=5, radius=radius)
    tm.apply_translation(centre)
    mesh = Mesh.from_arrays(tm.vertices, tm.faces)
    return build(mesh, BuildParams(kind="surface", max_level=LEVEL)), mesh


@pytest.fixture(scope="module")
def spheres():
    (a, ma), (b, mb) = _sphere(C1, R1), _sphere(C2, R2)
    return a, b, SignedDistance(ma), SignedDistance(mb)


def _rng_points(n=4000, seed=1):
    return np.random.default_rng(seed).uniform(-1.0, 1.2, size=(n, 3))


def test_operand_is_the_adf_and_follows_its_transform(spheres):
    a, _, sa, _ = spheres
    p = _rng_points()
    assert np.array_equal(Operand(a).signed(p), __import__("adf_addon.core.sampling", fromlist=["sample"]).sample(a, p))
    # Moved by (0.3, 0, 0) and scaled 2x: the sphere of radius 1 at (0.3, 0, 0).
    m = np.diag([2.0, 2.0, 2.0, 1.0])
    m[0, 3] = 0.3
    moved = Operand(a, m)
    near = np.random.default_rng(2).normal(size=(3000, 3))
    near = (0.3, 0.0, 0.0) + near / np.linalg.norm(near, axis=1)[:, None] * np.random.default_rng(3).uniform(
        0.8, 1.2, (3000, 1))
    exact = np.linalg.norm(near - (0.3, 0.0, 0.0), axis=1) - 1.0
    assert np.abs(moved.signed(near) - exact).max() < 2 * 2 * a.finest_cell  # the ADF's own error, doubled
    lo, hi = moved.bounds()
    assert np.all(lo <= (-0.7, -1.0, -1.0)) and np.all(hi >= (1.3, 1.0, 1.0))


def test_sharp_booleans_are_min_and_max(spheres):
    a, b, _, _ = spheres
    A, B = Operand(a), Operand(b)
    p = _rng_points()
    fa, fb = A.signed(p), B.signed(p)
    assert np.array_equal(combine("union", [A, B]).signed(p), np.minimum(fa, fb))
    assert np.array_equal(combine("intersection", [A, B]).signed(p), np.maximum(fa, fb))
    assert np.array_equal(combine("difference", [A, B]).signed(p), np.maximum(fa, -fb))


def test_smooth_min_blends_only_near_the_seam():
    rng = np.random.default_rng(4)
    a, b, r = rng.normal(size=10_000), rng.normal(size=10_000), 0.3
    s = smooth_min(a, b, r)
    far = np.abs(a - b) >= r
    assert np.array_equal(s[far], np.minimum(a, b)[far])
    assert np.all(s <= np.minimum(a, b)) and np.all(np.minimum(a, b) - s <= r / 4 + 1e-15)
    assert np.array_equal(smooth_min(a, b, 0.0), np.minimum(a, b))


@pytest.mark.parametrize("make", [
    lambda A, B: combine("union", [A, B], blend=0.15),
    lambda A, B: combine("difference", [A, B], blend=0.1),
    lambda A, B: combine("intersection", [A, B]),
    lambda A, B: shell(A, 0.05, "inward"), lambda A, B: shell(A, 0.05, "outward"),
    lambda A, B: shell(A, 0.05, "centred"), lambda A, B: offset(A, -0.1), lambda A, B: morph(A, B, 0.3),
], ids=["smooth union", "smooth difference", "intersection", "shell inward", "shell outward", "shell centred",
        "offset", "morph"])
def test_no_operation_is_steeper_than_its_operands(spheres, make):
    """|f(p) - f(q)| <= max over operands of |g(p) - g(q)|: every operation is 1-Lipschitz in its operands'
    values, so the combined field is exactly as safe for sphere-tracing steps and the builder's crossing test
    as its steepest operand (an ADF's trilinear reconstruction itself is only about 1-Lipschitz)."""
    a, b, _, _ = spheres
    A, B = Operand(a), Operand(b)
    field = make(A, B)
    rng = np.random.default_rng(5)
    p = rng.uniform(-1.0, 1.2, size=(20_000, 3))
    q = p + rng.normal(scale=0.05, size=p.shape)
    change = np.abs(field.signed(p) - field.signed(q))
    operands = np.maximum(np.abs(A.signed(p) - A.signed(q)), np.abs(B.signed(p) - B.signed(q)))
    assert np.all(change <= operands + 1e-12), (change - operands).max()


def test_shell_sides_and_morph_ends(spheres):
    a, b, _, _ = spheres
    A, B = Operand(a), Operand(b)
    radial = np.array([[r, 0.0, 0.0] for r in (0.40, 0.47, 0.49, 0.51, 0.53, 0.60)])  # sphere A: surface at 0.5
    # A 0.04 wall: inward 0.46..0.50, outward 0.50..0.54, centred 0.48..0.52.
    inside = {"inward": [False, True, True, False, False, False], "outward": [False, False, False, True, True, False],
              "centred": [False, False, True, True, False, False]}
    for side, want in inside.items():
        got = shell(A, 0.04, side).signed(radial) < 0
        assert got.tolist() == want, (side, got)
    p = _rng_points(500)
    assert np.array_equal(morph(A, B, 0.0).signed(p), A.signed(p))
    assert np.array_equal(morph(A, B, 1.0).signed(p), B.signed(p))


@pytest.mark.parametrize(("call", "message"), [
    (lambda A, B: shell(A, 0.0), "thickness must be positive"),
    (lambda A, B: shell(A, -0.1), "thickness must be positive"),
    (lambda A, B: shell(A, 5.0), "not smaller than the object"),
    (lambda A, B: shell(A, 0.1, "sideways"), "unknown shell side"),
    (lambda A, B: combine("union", [A, B], blend=2.0), "would melt it away"),
    (lambda A, B: combine("union", [A, B], blend=-0.1), "0 (sharp) or positive"),
    (lambda A, B: combine("union", [A]), "two or more operands"),
    (lambda A, B: combine("xor", [A, B]), "unknown operation"),
    (lambda A, B: morph(A, B, 1.5), "within [0, 1]"),
    (lambda A, B: morph(A, B, float("nan")), "must be finite"),
    (lambda A, B: offset(A, -1.0), "to nothing"),
    (lambda A, B: Operand("not an adf"), "has no ADF"),
    (lambda A, B: Operand(A.adf, np.zeros((4, 4))), "last row must be 0 0 0 1"),
    (lambda A, B: Operand(A.adf, np.diag([1.0, 0.0, 1.0, 1.0])), "singular"),
])
def test_bad_input_is_a_clear_error(spheres, call, message):
    a, b, _, _ = spheres
    with pytest.raises(ParameterError, match=message.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(")
                       .replace(")", r"\)")):
        call(Operand(a), Operand(b))


@pytest.mark.parametrize("operation", ["union", "intersection", "difference"])
def test_bakes_against_the_exact_field(spheres, operation):
    """Smooth booleans: max |bake - exact formula| near the surface <= threshold + the operands' own error.

    Sharp ones leave a crease that trilinear leaves at the max level cannot follow: measured 0.25-0.38
    finest cell here (the builder reports those leaves, as it does at a mesh's sharp edges); guarded at 0.5.
    """
    a, b, sa, sb = spheres
    A, B = Operand(a), Operand(b)
    exact = [Exact(sa, A.bounds()), Exact(sb, B.bounds())]
    own = max(error_vs_field(a, exact[0])["max"], error_vs_field(b, exact[1])["max"])
    smooth = bake(combine(operation, [A, B], blend=0.1), max_level=LEVEL)
    err = error_vs_field(smooth, combine(operation, exact, blend=0.1))
    assert err["points"] == 20_000 and err["max"] <= smooth.info["threshold"] + own, (err, own)
    sharp = bake(combine(operation, [A, B]), max_level=LEVEL)
    e = sharp.info["error_vs_field"]
    assert e["points"] == 20_000 and e["max"] <= 0.5 * sharp.finest_cell, e
    assert sharp.info["bake"]["field"]["operation"] == operation and sharp.info["mesh"] is None


def test_difference_collapses_carved_cells(spheres):
    """Cells the difference carved away hold no surface: the bake keeps them coarse (fewer leaves than A's
    surface region would need if both spheres' surfaces were refined)."""
    a, b, _, _ = spheres
    diff = bake(combine("difference", [Operand(a), Operand(b)]), max_level=LEVEL, check_points=0)
    union = bake(combine("union", [Operand(a), Operand(b)]), max_level=LEVEL, check_points=0)
    # The part of B outside A is carved away in the difference and kept in the union: its cells collapse.
    p = np.array([[0.85, 0.1, 0.05]])  # on B's surface, outside A
    from adf_addon.core.sampling import leaf_level_at

    assert leaf_level_at(union, p)[0] == LEVEL and leaf_level_at(diff, p)[0] < LEVEL


def test_cli_combine_offset_shell_morph(tmp_path, spheres):
    a, b, _, _ = spheres
    storage.save(a, tmp_path / "a.npz")
    storage.save(b, tmp_path / "b.npz")
    (tmp_path / "T.json").write_text(json.dumps([np.eye(4).tolist(), [[1, 0, 0, 0.1], [0, 1, 0, 0], [0, 0, 1, 0],
                                                                       [0, 0, 0, 1]]]))

    def run(*args):
        return subprocess.run([sys.executable, "-m", "adf_addon", *args], cwd=ROOT, capture_output=True, text=True,
                              timeout=300)

    for args in (["combine", "union", "a.npz", "b.npz", "--transforms", "T.json", "--blend", "0.05"],
                 ["offset", "a.npz", "0.05"], ["shell", "a.npz", "0.04", "--side", "centred"],
                 ["morph", "a.npz", "b.npz", "0.5"]):
        proc = run(*[str(tmp_path / x) if x.endswith((".npz", ".json")) else x for x in args],
                   "-o", str(tmp_path / "out.npz"), "--json")
        assert proc.returncode == 0, (args, proc.stderr[-2000:])
        stats = json.loads(proc.stdout)
        assert stats["error_vs_field"]["points"] > 1000 and stats["error_vs_field"]["max"] < 5 * a.finest_cell
        assert stats["max_level"] == a.max_level and stats["kind"] == a.kind  # unset: the first operand's
        assert storage.load(tmp_path / "out.npz").leaf_count == stats["leaves"]
    # Bad input: a one-line error, exit 2, nothing written.
    out = tmp_path / "never.npz"
    for args in (["shell", str(tmp_path / "a.npz"), "0"], ["morph", str(tmp_path / "a.npz"), str(tmp_path / "b.npz"),
                                                           "-0.5"],
                 ["combine", "union", str(tmp_path / "a.npz"), str(tmp_path / "b.npz"), "--transforms",
                  str(tmp_path / "T.json"), str(tmp_path / "a.npz")]):
        proc = run(*args, "-o", str(out))
        assert proc.returncode == 2 and proc.stderr.startswith("error: ") and len(proc.stderr.splitlines()) == 1, (
            args, proc.stderr)
        assert not out.exists()
