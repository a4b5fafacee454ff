"""The builder's output is frozen: ADFs bit-identical to stored digests of the builder before issue 12's
overhead work, so speed work on ``core/build.py`` and ``core/sample_cache.py`` cannot change a leaf, a
sample bit, a sheet leaf, a sign or the count of exact queries unnoticed.

The digests in ``tests/data/build_digests.json`` were computed by this file's ``--write`` mode on the
builder before that work: first on a392263, then (after main's sheet leaves and thinner default shell,
which change sheet ADFs on purpose) on main at f24a33f, each time with this file copied into
``git archive <commit>`` extracted next to ``shared/``; the overhead work matched both. Rewritten since for
issue 15's second look at cells above the max level (``core/threshold.py`` ``DENSE_MARGIN``: fewer leaves on
purpose; with it switched off the builder still matched the previous digests bit for bit), and for issue 22's
honest tree estimate (``BYTES_PER_FACE`` 400 -> 460: less room for cells under a budget, so only the two
budget-limited cases changed; the L5 one's budget went 0.45 -> 0.5 MiB to stop inside level 5 as before;
all 13 match on numpy 1.26 and 2.5, ``tests/test_numpy1.py``), and for issue 25's exact winding number near 1/2
(``core/distance.py``: the sign where libigl's Barnes-Hut value is within 0.4 of 1/2 is now the exact one's, the
nearest integer less the hole caps' exact value, not the reference approximation's, so it cannot depend on the
tree; 5 of 13 changed, by little: one bunny sample's sign at L7 (exact w 0.50016, reference 0.49941), two teapot
samples, one sheet triangle of the sphere-with-sheet demo (probe at w just above 1/2: 120 -> 119 sheet faces,
1270 -> 1272 sheet leaves); leaves and query counts unchanged), and for issue 26's rim leaves (``core/rims.py``:
the digests pin the rim arrays too; only the ADFs with a sheet's rim changed — see the commits: first the rule and
the channels, then rim leaves only where the sheet's slab passes, which changed only the four cases' rim arrays).
Rewrite them only
for a change that is *meant* to change the ADF (and say so in its commit):

    .venv/bin/python tests/test_build_identity.py --write
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DIGESTS = ROOT / "tests" / "data" / "build_digests.json"
SHARED = ROOT.parent / "shared" / "meshes"

#: name -> (mesh, BuildParams keyword arguments, sign inheritance). Small levels: the whole file runs in seconds.
CASES = {
    "bunny_surface_L6": ("stanford-bunny.obj", dict(kind="surface", max_level=6, error=1e-4), True),
    "bunny_surface_L7_reference_engine": ("stanford-bunny.obj", dict(kind="surface", max_level=7, error=1e-4), False),
    "bunny_boundary_L7": ("stanford-bunny.obj", dict(kind="boundary", max_level=7, error=1e-4), True),
    "suzanne_global_L5": ("suzanne.obj", dict(kind="global", max_level=5, error=1e-3), True),
    "suzanne_global_L6_tight_budget": ("suzanne.obj", dict(kind="global", max_level=6, max_memory_mb=3.0), True),
    "spot_surface_L6_crack_free": ("spot.obj", dict(kind="surface", max_level=6, error=6.45e-4, crack_free=True), True),
    "teapot_surface_L6": ("teapot.obj", dict(kind="surface", max_level=6), True),
    "sheet_sphere_surface_L6": ("demo:sphere_with_sheet", dict(kind="surface", max_level=6), True),
    "sheet_sphere_boundary_L6_crack_free": (
        "demo:sphere_with_sheet", dict(kind="boundary", max_level=6, crack_free=True), True),
    "sheet_disc_global_L5": ("demo:tilted_disc", dict(kind="global", max_level=5), True),
    "suzanne_surface_L0": ("suzanne.obj", dict(kind="surface", max_level=0), True),
    "suzanne_boundary_L3_error_0": ("suzanne.obj", dict(kind="boundary", max_level=3, error=0.0), True),
    "suzanne_global_L5_budget_stops_early": ("suzanne.obj", dict(kind="global", max_level=5, max_memory_mb=0.5), True),
}


def _mesh(spec: str):
    from adf_addon.core import Mesh

    if spec.startswith("demo:"):
        from benchmarks.sheets import scenes

        return getattr(scenes, spec[5:])()
    path = SHARED / spec
    if not path.is_file():
        pytest.fail(f"real test mesh missing: {path}")
    return Mesh.from_file(path)


def _sha(array: np.ndarray) -> str:
    a = np.ascontiguousarray(array)
    return hashlib.sha256(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes()).hexdigest()


def digest(adf, distance) -> dict:
    """JSON-able facts that pin an ADF down bit for bit, with the build's query and sign counts."""
    info = adf.info
    return {
        "leaf_level": _sha(adf.leaf_level),
        "sample_value": _sha(adf.sample_value),
        "sample_key": _sha(adf.sample_key),
        "sheet_leaf": _sha(adf.sheet_leaf),
        "sheet_mask": _sha(adf.sheet_mask),
        "sheet_half": float(adf.sheet_half).hex(),
        "rim_leaf": _sha(adf.rim_leaf),
        "rim_value": _sha(adf.rim_value),
        "rim_code": _sha(adf.rim_code),
        "leaves": adf.leaf_count,
        "samples": adf.sample_count,
        "exact_queries": info["exact_queries"],
        "sign_inherited": info["sign_inherited"],
        "winding_queries": distance.winding_queries,
        "budget_limited": info["budget_limited"],
        "level_reached": info["level_reached"],
        "max_leaf_error_estimate": float(info["max_leaf_error_estimate"]).hex(),
        "surface_stopped_by_max_level": info["surface_stopped_by_max_level"],
        "threshold_unmet": info["threshold_unmet"],
        "crack_free": info.get("crack_free"),
        "warnings": info["warnings"],
    }


def build_case(name: str) -> dict:
    from adf_addon.core import BuildParams, SignedDistance, build

    spec, kwargs, inherit = CASES[name]
    mesh = _mesh(spec)
    distance = SignedDistance(mesh, sign_inheritance=inherit)
    adf = build(mesh, BuildParams(**kwargs), distance=distance)
    # JSON round trip: tuples become lists, floats keep their repr.
    return json.loads(json.dumps(digest(adf, distance)))


@pytest.mark.parametrize("name", sorted(CASES))
def test_build_is_bit_identical_to_the_frozen_digest(name):
    stored = json.loads(DIGESTS.read_text())
    assert name in stored, f"no stored digest for {name}: compute it on the reference commit (--write)"
    got = build_case(name)
    diff = {k: (stored[name].get(k), v) for k, v in got.items() if stored[name].get(k) != v}
    assert not diff, f"{name}: the ADF differs from the frozen builder's: {diff}"


def test_the_cases_cover_the_builders_branches():
    stored = json.loads(DIGESTS.read_text())
    # Each branch the digests are meant to pin is really exercised by some case.
    assert {CASES[n][1]["kind"] for n in CASES} == {"global", "boundary", "surface"}
    assert any(stored[n]["budget_limited"] for n in CASES)
    assert any(stored[n]["crack_free"] for n in CASES)
    assert any(stored[n]["sign_inherited"] for n in CASES)
    assert any(not CASES[n][2] and stored[n]["sign_inherited"] == 0 for n in CASES)


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    if "--write" not in sys.argv:
        raise SystemExit("usage: tests/test_build_identity.py --write  (recomputes the frozen digests)")
    out = {name: build_case(name) for name in sorted(CASES)}
    DIGESTS.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(out)} digests to {DIGESTS}")
