"""Every background-mode bpy case, each in its own subprocess, on every tested Blender (see blender_testing.py).

Test ids name the Blender first: ``test_case[4.5-case_delete]``; ``-k 4.5`` or
``ADF_BLENDER=4.5`` runs one version's cases only.
"""

import ast

import pytest
from blender_testing import (  # noqa: F401 (the extension_zip fixture)
    HERE,
    CasePool,
    check,
    extension_zip_fixture,
    run_case,
    selected_series,
)

pytestmark = pytest.mark.blender


def _case_names() -> list[str]:
    """``case_*`` functions of the cases modules, found without importing them (they need bpy)."""
    names = []
    for path in sorted(HERE.glob("cases_*.py")):
        tree = ast.parse(path.read_text())
        names += [n.name for n in tree.body if isinstance(n, ast.FunctionDef) and n.name.startswith("case_")]
    return names


CASES = _case_names()
SERIES = selected_series()
#: (series, case) of every pooled case, by case then version (so both versions of a case run side by side).
RUNS = [(series, case) for case in CASES if case != "case_installed_zip" for series in SERIES]


@pytest.fixture(scope="session")
def case_pool(request, tmp_path_factory):
    """Start every selected ``test_case`` of this session ahead, in test order (see blender_testing.CasePool)."""
    pool = CasePool(tmp_path_factory)
    for item in request.session.items:
        params = getattr(getattr(item, "callspec", None), "params", {})
        if getattr(item, "originalname", None) == "test_case" and "case" in params:
            pool.submit(params["case"], params["series"])
    yield pool
    pool.shutdown()


def test_cases_found():
    assert "case_register_cycle_50" in CASES and "case_installed_zip" in CASES and len(CASES) >= 15
    assert len(set(CASES)) == len(CASES), "two cases modules define the same case name"


@pytest.mark.parametrize(("series", "case"), RUNS, ids=[f"{s}-{c}" for s, c in RUNS])
def test_case(series, case, case_pool):
    check(case_pool.result(case, series))


@pytest.mark.parametrize("series", SERIES)
def test_installed_zip(series, extension_zip, tmp_path):
    run_case("case_installed_zip", tmp_path, env={"ADF_TEST_ZIP": str(extension_zip)}, series=series)
