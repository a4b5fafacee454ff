"""Where and with what a benchmark ran: package versions, git revision, machine.

Every benchmark report records these so a reader can tell whether two numbers
are comparable; one module owns them so the reports agree on what they record.
"""

from __future__ import annotations

import importlib.metadata as md
import os
import platform
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("numpy", "libigl", "trimesh", "moderngl", "bpy")


def versions(packages=PACKAGES) -> dict:
    """Python and package versions (None for a package that is not installed)."""
    out = {"python": platform.python_version()}
    for pkg in packages:
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out


def git_revision() -> str:
    """Short HEAD revision, ``+dirty`` when the tree has uncommitted changes."""
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=ROOT, capture_output=True, text=True).stdout
        return rev.strip() + ("+dirty" if dirty.strip() else "")
    except OSError:
        return "unknown"


def machine() -> dict:
    """Platform, CPU count and processor name."""
    return {"platform": platform.platform(), "cpus": os.cpu_count(), "processor": platform.processor()}
