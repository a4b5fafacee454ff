"""Running a bpy case in a subprocess, and the extension zip fixture (the pytest side; imports no bpy).

The pytest process itself never imports bpy: every bpy case runs in its own
``python tests/blender/run_case.py CASE TMP`` subprocess with
``BLENDER_USER_RESOURCES`` pointing into the test's tmp dir.
"""

import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
RUNNER = HERE / "run_case.py"
#: Blender platform suffix of the zips built for this machine.
ZIP_PLATFORM = {
    ("Linux", "x86_64"): "linux_x64",
    ("Darwin", "arm64"): "macos_arm64",
    ("Windows", "AMD64"): "windows_x64",
}.get((platform.system(), platform.machine()))


def run_case(case: str, tmp_path: Path, env: dict | None = None, timeout: float = 180.0) -> str:
    """Run one case in a fresh interpreter; fail with its output unless it printed ``CASE OK``."""
    full_env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "res"), **(env or {}))
    proc = subprocess.run(
        [sys.executable, str(RUNNER), case, str(tmp_path)], cwd=ROOT, env=full_env,
        capture_output=True, text=True, timeout=timeout,
    )
    if proc.returncode != 0 or f"CASE OK {case}" not in proc.stdout:
        pytest.fail(f"{case} failed (exit {proc.returncode})\n--- stdout\n{proc.stdout[-8000:]}\n"
                    f"--- stderr\n{proc.stderr[-8000:]}", pytrace=False)
    return proc.stdout


_BUILT: dict = {}


@pytest.fixture(scope="session", name="extension_zip")
def extension_zip_fixture(tmp_path_factory) -> Path:
    """The extension zip for this platform, built by scripts/build_extension.py into a tmp dir.

    Wheels are cached in the repository's wheels/ (ignored by git); only the
    first run on a machine downloads them from PyPI. Test modules import this
    fixture (there is deliberately no conftest.py here: other test modules do
    ``from conftest import ...`` and a second conftest would shadow theirs);
    ``_BUILT`` makes the two imports share one build.
    """
    if "zip" in _BUILT:
        return _BUILT["zip"]
    if ZIP_PLATFORM is None:
        pytest.skip(f"no extension platform for {platform.system()} {platform.machine()}")
    out = tmp_path_factory.mktemp("extension")
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "build_extension.py"),
         "--build-dir", str(out / "build"), "--dist", str(out / "dist")],
        cwd=ROOT, capture_output=True, text=True, timeout=900,
    )
    if proc.returncode != 0:
        pytest.fail(f"scripts/build_extension.py failed\n{proc.stdout[-6000:]}\n{proc.stderr[-6000:]}", pytrace=False)
    zips = sorted((out / "dist").glob(f"adf_preview-*-{ZIP_PLATFORM}.zip"))
    assert len(zips) == 1, sorted(p.name for p in (out / "dist").iterdir())
    _BUILT["zip"] = zips[0]
    return zips[0]
