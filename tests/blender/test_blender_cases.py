"""Every background-mode bpy case, each in its own subprocess, on every tested Blender (see blender_testing.py).

Test ids name the Blender run first: ``test_case[4.5-case_delete]``,
``test_case[5.3-opengl-case_overlay_depth_composite]``; ``-k 4.5`` or
``ADF_BLENDER=4.5`` runs one version's cases only; ``ADF_CASE_TIMES=FILE`` appends every case's seconds to
FILE.
"""

import os

import numpy as np
import pytest
from blender_testing import (  # noqa: F401 (the extension_zips fixture)
    BLENDERS,
    CasePool,
    case_functions,
    check,
    extension_zips_fixture,
    heavy_cases,
    run_case,
    runs_case,
    selected_series,
)

pytestmark = pytest.mark.blender

CASES = case_functions()
SERIES = selected_series()
#: (series, case) of every pooled case, by case then version (so the versions of a case run side by side).
RUNS = [(series, case) for case in CASES if case != "case_installed_zip" for series in SERIES
        if runs_case(series, case)]
#: Where each run's installed-zip case left its overlay mask (series -> .npy path), for the backends' comparison.
INSTALLED_FRAMES: dict = {}
#: IoU the installed extension's overlay must reach between Blender 5.3's Vulkan and OpenGL backends.
BACKENDS_IOU = 0.999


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
    drawing = [c for c, d in CASES.items() if d]
    assert "case_installed_zip" in drawing and "case_overlay_depth_composite" in drawing, drawing
    assert "case_version_specific_paths" not in drawing
    # Heavy cases: left out of 5.0 only; 4.5, 5.2 and 5.3 run them.
    heavy = heavy_cases()
    assert {"case_progressive_build", "case_million_triangles_progress_and_budget"} <= heavy <= set(CASES)
    assert not any(runs_case("5.0", c) for c in heavy)
    assert all(runs_case(s, c) for c in heavy for s in ("4.5", "5.2", "5.3"))
    assert runs_case("5.0", "case_register_cycle_50")


@pytest.mark.parametrize(("series", "case"), RUNS, ids=[f"{s}-{c}" for s, c in RUNS])
def test_case(series, case, case_pool):
    run = case_pool.result(case, series)
    if os.environ.get("ADF_CASE_TIMES"):  # a file to append each case's seconds to (to see where the suite's time goes)
        with open(os.environ["ADF_CASE_TIMES"], "a") as f:
            f.write(f"{run.seconds:8.1f} {series} {case}\n")
    check(run)


@pytest.mark.parametrize("series", SERIES)
def test_installed_zip(series, extension_zips, tmp_path):
    """Install this platform's zip for the Blender's Python and use it (cases_install.case_installed_zip)."""
    tag = BLENDERS[series].python_tag
    other = next(z for t, z in extension_zips.items() if t != tag)  # the other Python's zip: refused
    frame = tmp_path / "installed-overlay.npy"
    run_case("case_installed_zip", tmp_path, series=series, timeout=600.0, env={
        "ADF_TEST_ZIP": str(extension_zips[tag]), "ADF_TEST_OTHER_ZIP": str(other), "ADF_TEST_FRAME": str(frame)})
    INSTALLED_FRAMES[series] = frame


def test_installed_zip_vulkan_matches_opengl():
    """The installed extension's overlay on Blender 5.3: Vulkan and OpenGL draw the same pixels (IoU >= 0.999)."""
    runs = ("5.3", "5.3-opengl")
    if not set(runs) <= set(SERIES):
        pytest.skip("needs both 5.3 runs (ADF_BLENDER unset or naming 5.3)")
    missing = [s for s in runs if s not in INSTALLED_FRAMES or not INSTALLED_FRAMES[s].is_file()]
    assert not missing, f"test_installed_zip did not leave a frame for {missing}"
    vulkan, opengl = (np.load(INSTALLED_FRAMES[s]) for s in runs)
    assert vulkan.shape == opengl.shape and vulkan.sum() > 1000, (vulkan.shape, opengl.shape, vulkan.sum())
    iou = np.logical_and(vulkan, opengl).sum() / np.logical_or(vulkan, opengl).sum()
    print(f"installed overlay, Vulkan vs OpenGL: IoU {iou:.5f} ({vulkan.sum()} / {opengl.sum()} pixels)")
    assert iou >= BACKENDS_IOU, iou
