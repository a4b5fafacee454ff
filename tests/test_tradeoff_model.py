"""``planning.tradeoff_model.suggest``: following its suggestion meets the target within twice the predicted memory."""

import pytest
from conftest import shared_mesh_path

from adf_addon.cli.demo_shapes import demo_mesh
from adf_addon.core import BuildParams, Mesh, ParameterError, SignedDistance, build
from adf_addon.core.stats import measure_error, summary
from adf_addon.planning import tradeoff_model as tm


def _follow(mesh, target_fraction: float, **kwargs):
    """Suggest for ``target_fraction`` x the domain size, build what was suggested, measure it."""
    distance = SignedDistance(mesh)
    target = target_fraction * tm.domain_size(mesh)
    s = tm.suggest(mesh, target, distance=distance, **kwargs)
    adf = build(mesh, BuildParams(kind=s["kind"], max_level=s["max_level"], error=s["error"]), distance=distance)
    measured = measure_error(adf, distance)  # the CLI's default: 100k fresh points
    return target, s, adf, measured


@pytest.mark.slow
@pytest.mark.parametrize(
    "shape, fraction",
    [
        ("torus", 2e-3),  # generated, smooth with a hole
        ("spot", 2e-3),  # real mesh: 13 open patches, sharp creases at the seams
    ],
)
def test_following_the_suggestion_meets_the_target(shape, fraction):
    mesh = demo_mesh("torus") if shape == "torus" else Mesh.from_file(shared_mesh_path("spot.obj"))
    target, s, adf, measured = _follow(mesh, fraction)
    assert s["meets_target"] and s["kind"] in tm.KINDS
    assert s["predicted_error"] <= target
    assert measured["band"]["max"] <= target, (s, measured["band"])
    assert summary(adf)["bytes_resident"] <= 2 * s["predicted_bytes"], s
    assert adf.leaf_count <= 2 * s["predicted_leaves"]
    assert not adf.info["budget_limited"]


def test_a_tight_memory_budget_is_respected_and_reported():
    mesh = demo_mesh("sphere")
    p = tm.probe(mesh, surface=False)
    size = tm.domain_size(mesh)
    free = tm.suggest(mesh, 1e-4 * size, kinds=("boundary",), probe_result=p)
    tight = tm.suggest(mesh, 1e-4 * size, max_memory_mb=0.5, kinds=("boundary",), probe_result=p)
    assert tight["predicted_build_bytes"] <= 0.5 * 2**20 or tight["max_level"] == tm.PROBE_LEVELS[0]
    assert not tight["meets_target"]
    assert tight["max_level"] < free["max_level"]
    assert tight["predicted_error"] > free["predicted_error"]


def test_predictions_are_monotone_in_level_and_threshold():
    mesh = demo_mesh("torus")
    p = tm.probe(mesh, surface=True)
    size = tm.domain_size(mesh)
    by_level = [tm.predict(p, "boundary", lv, 1e-4 * size) for lv in range(5, 11)]
    assert all(a["leaves"] <= b["leaves"] for a, b in zip(by_level, by_level[1:], strict=False))
    assert all(a["error"] >= b["error"] for a, b in zip(by_level, by_level[1:], strict=False))
    coarse, fine = (tm.predict(p, "boundary", 9, t * size) for t in (1e-3, 1e-5))
    assert coarse["leaves"] <= fine["leaves"]
    assert tm.predict(p, "surface", 9, 1e-4 * size)["leaves"] >= tm.predict(p, "boundary", 9, 1e-4 * size)["leaves"]


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_targets_raise(bad):
    with pytest.raises(ParameterError):
        tm.suggest(demo_mesh("box"), bad)
