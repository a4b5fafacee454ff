"""Every background-mode bpy case, each in its own subprocess (see run_case.py)."""

import ast

import pytest
from blender_testing import HERE, extension_zip_fixture, run_case  # noqa: F401 (the extension_zip fixture)

pytestmark = pytest.mark.blender


def _case_names() -> list[str]:
    """``case_*`` functions of the cases modules, found without importing them (they need bpy)."""
    names = []
    for path in sorted(HERE.glob("cases_*.py")):
        tree = ast.parse(path.read_text())
        names += [n.name for n in tree.body if isinstance(n, ast.FunctionDef) and n.name.startswith("case_")]
    return names


CASES = _case_names()


def test_cases_found():
    assert "case_register_cycle_50" in CASES and "case_installed_zip" in CASES and len(CASES) >= 15


@pytest.mark.parametrize("case", [c for c in CASES if c != "case_installed_zip"])
def test_case(case, tmp_path):
    run_case(case, tmp_path)


def test_installed_zip(extension_zip, tmp_path):
    run_case("case_installed_zip", tmp_path, env={"ADF_TEST_ZIP": str(extension_zip)})
