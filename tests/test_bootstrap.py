"""scripts/bootstrap.sh on a machine without the Pythons it needs: it stops and says how to get them.

The bootstrap must never silently test fewer Blenders: without Python 3.13
(bpy 5.1-5.3) it exits non-zero before making any environment, naming
pyenv and the variable that points at an interpreter.
"""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The system's own directories: the bootstrap's tools (dpkg and what it needs), without pyenv's shims.
SYSTEM_PATH = "/usr/sbin:/usr/bin:/sbin:/bin"


def test_missing_python_stops_with_how_to_get_it(tmp_path):
    if shutil.which("python3.13", path=SYSTEM_PATH) or shutil.which("dpkg", path=SYSTEM_PATH) is None:
        pytest.skip("this system has Python 3.13 of its own (or no dpkg): nothing to take away")
    env = {"PATH": SYSTEM_PATH, "HOME": str(tmp_path)}  # no pyenv on PATH, no ~/.pyenv
    proc = subprocess.run(["/bin/bash", str(ROOT / "scripts" / "bootstrap.sh")], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, (proc.returncode, proc.stdout, proc.stderr)
    assert "Python 3.13 is required and was not found" in proc.stderr, proc.stderr
    assert "pyenv install 3.13" in proc.stderr and "PYTHON313" in proc.stderr, proc.stderr
    assert "fewer Blenders" in proc.stderr
    assert not any(p.name.startswith(".venv") for p in tmp_path.iterdir())


def test_bootstrap_finds_pythons_here():
    """Where both Pythons exist (this machine, CI), the lookup finds 3.13 and 3.11 as the script does."""
    script = (ROOT / "scripts" / "bootstrap.sh").read_text()
    body = script[script.index("find_python() {"):script.index("# make_venv DIR")]
    out = {}
    for want in ("3.13", "3.11"):
        proc = subprocess.run(["/bin/bash", "-c", f'{body}\nfind_python {want} "x"'], capture_output=True,
                              text=True, timeout=60, env=dict(os.environ))
        assert proc.returncode == 0, proc.stderr
        out[want] = proc.stdout.strip()
        version = subprocess.run([out[want], "-c", "import sys; print('%d.%d' % sys.version_info[:2])"],
                                 capture_output=True, text=True, check=True).stdout.strip()
        assert version == want, (want, out[want], version)
