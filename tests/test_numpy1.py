"""The numpy 1 leg: the identity digests and the GPU/CPU conformance on numpy 1.26 as well as numpy 2.

The project's environment (``.venv``, Blender 5.3's Python 3.13) has numpy 2,
whose type promotion (NEP 50) differs from numpy 1's in float32 code: a
numpy-2-only suite could let a build drift on Blender 4.5 (numpy 1.26)
unseen. So these two test files run again, in a fresh process, in the
Blender 4.5 environment ``.venv-blender-4.5`` (numpy 1.26.4 and moderngl,
``requirements-blender-4.5.txt``), and must pass there with the same digests.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
VENV = ROOT / ".venv-blender-4.5"
PYTHON = VENV / ("Scripts/python.exe" if os.name == "nt" else "bin/python")
FILES = ("tests/test_build_identity.py", "tests/test_gpu_conformance.py")


def _numpy1_python() -> Path:
    if not PYTHON.is_file():
        why = f"no {VENV.name} (make it with: bash scripts/bootstrap.sh)"
        if os.environ.get("ADF_REQUIRE_BLENDERS") == "1":
            pytest.fail(why, pytrace=False)
        pytest.skip(why)
    return PYTHON


def test_this_process_is_numpy2():
    """The main environment is the newest Blender's: numpy 2 (the other leg is numpy 1)."""
    assert int(np.__version__.split(".")[0]) >= 2, np.__version__


@pytest.mark.slow
def test_identity_and_conformance_on_numpy1(tmp_path):
    python = _numpy1_python()
    version = subprocess.run([str(python), "-c", "import numpy; print(numpy.__version__)"], capture_output=True,
                             text=True, check=True).stdout.strip()
    assert version.startswith("1.26."), version
    proc = subprocess.run([str(python), "-m", "pytest", "-q", "-p", "no:cacheprovider", *FILES],
                          cwd=ROOT, capture_output=True, text=True, timeout=900,
                          env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"))
    tail = proc.stdout[-3000:] + proc.stderr[-2000:]
    assert proc.returncode == 0, tail
    summary = re.search(r"(\d+) passed", proc.stdout)
    assert summary and int(summary.group(1)) >= 40, tail  # the digests and conformance cases ran, not skipped
    assert "failed" not in proc.stdout.splitlines()[-1], tail
    print(f"numpy {version} ({sys.executable} is numpy {np.__version__}): {proc.stdout.splitlines()[-1]}")
