"""``target_error``: the build picks its max level and threshold with the trade-off model (``planning.target``)."""

import numpy as np
import pytest

from adf_addon.cli.demo_shapes import demo_mesh
from adf_addon.core import BuildParams, SignedDistance, build
from adf_addon.core.stats import measure_error
from adf_addon.planning import planned_build
from adf_addon.planning import tradeoff_model as tm
from adf_addon.planning.target import plan


@pytest.fixture(scope="module")
def torus():
    mesh = demo_mesh("torus")
    return mesh, SignedDistance(mesh)


def test_without_a_target_the_parameters_pass_through(torus):
    mesh, dist = torus
    params = BuildParams(kind="surface", max_level=5, error=1e-3)
    assert plan(mesh, params, dist) == (params, None)
    assert build(mesh, params, distance=dist).info["plan"] is None


@pytest.mark.parametrize("kind", ["surface", "boundary"])
def test_a_target_builds_what_the_model_suggests_and_meets_it(torus, kind):
    mesh, dist = torus
    target = 2e-3 * tm.domain_size(mesh)
    adf = planned_build(mesh, BuildParams(kind=kind, target_error=target), distance=dist)
    info = adf.info["plan"]
    s = tm.suggest(mesh, target, distance=dist)
    expected = {o["kind"]: o for o in s["alternatives"]}[kind]
    # The same model the report shows, the user's kind kept.
    assert adf.kind == kind and info["kind"] == kind and info["model"] == "tradeoff_model"
    assert (adf.max_level, adf.info["threshold"]) == (expected["max_level"], expected["error"])
    assert adf.params["target_error"] is None and adf.params["max_level"] == expected["max_level"]
    assert info["meets_target"] and info["target_error"] == target
    measured = measure_error(adf, dist)
    assert measured["band"]["max"] <= target, (info, measured["band"])
    assert info["cheaper_kind"] in (None, *[k for k in tm.KINDS if k != kind])
    assert adf.info["seconds"]["plan"] > 0 and not adf.info["warnings"]


def test_max_level_is_a_ceiling_and_a_missed_target_is_reported(torus):
    mesh, dist = torus
    target = 1e-5 * tm.domain_size(mesh)
    adf = planned_build(mesh, BuildParams(kind="boundary", max_level=5, target_error=target), distance=dist)
    info = adf.info["plan"]
    assert adf.max_level == 5 and info["max_level"] == 5
    assert info["meets_target"] is False and info["predicted_error"] > target
    assert any("out of reach" in w for w in adf.info["warnings"])


def test_coarse_ceilings_are_predicted_pessimistically(torus):
    mesh, dist = torus
    p = tm.probe(mesh, dist, surface=False)
    floors = [tm.error_floor(p, lv) for lv in range(0, 9)]
    assert all(a >= b for a, b in zip(floors, floors[1:], strict=False)), floors
    # Below the probes the model never claims more accuracy than the coarsest probe measured.
    assert floors[3] >= 16 * min(floors[tm.PROBE_LEVELS[0]], p.size / 16)


def test_global_targets_use_the_threshold_not_the_model(torus):
    mesh, dist = torus
    target = 1e-2 * tm.domain_size(mesh)
    adf = planned_build(mesh, BuildParams(kind="global", max_level=6, target_error=target), distance=dist)
    info = adf.info["plan"]
    assert info["model"] == "threshold" and info["meets_target"] is None
    assert np.isclose(adf.info["threshold"], target / (tm.MARGIN * tm.KAPPA))
    assert measure_error(adf, dist)["box"]["max"] <= target


def test_builder_takes_explicit_settings_only():
    """Planning sits above the builder: ``build`` refuses a target and says where to plan it."""
    from adf_addon.core.errors import ParameterError

    with pytest.raises(ParameterError, match="planned_build"):
        build(demo_mesh("sphere"), BuildParams(target_error=0.01))


def test_core_never_imports_planning():
    """No import circle: nothing in core/ imports the planning layer (its probes are core builds)."""
    import pathlib

    core = pathlib.Path(__file__).resolve().parents[1] / "adf_addon" / "core"
    imports_planning = ("from ..planning", "from adf_addon.planning", "import adf_addon.planning")
    offenders = [
        p.name for p in core.glob("*.py")
        if any(line.lstrip().startswith(imports_planning) for line in p.read_text().splitlines())
    ]
    assert offenders == []
