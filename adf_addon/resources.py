"""Where the add-on's data files (GLSL shaders) are, installed or in the source tree.

Installed as a Blender extension, the package directory *is* the extension
directory and ``scripts/build_extension.py`` stages ``shaders/`` inside it.
Run from a checkout, ``shaders/`` sits beside the package at the repository
root. Both layouts are checked, installed first, so an installed extension
never picks up files from some unrelated checkout.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def shader_dirs() -> list[Path]:
    """Candidate shader directories, most specific first."""
    return [PACKAGE_DIR / "shaders", PACKAGE_DIR.parent / "shaders"]


def shaders_dir() -> Path:
    """The first existing shader directory; FileNotFoundError names every place looked at."""
    for d in shader_dirs():
        if d.is_dir():
            return d
    raise FileNotFoundError("ADF shaders not found in " + " or ".join(str(d) for d in shader_dirs()))


def shader_path(name: str) -> Path:
    """Path of shader file ``name`` (e.g. ``"adf_trace.frag"``); FileNotFoundError if missing."""
    path = shaders_dir() / name
    if not path.is_file():
        raise FileNotFoundError(f"ADF shader {name!r} not found in {path.parent}")
    return path


def read_shader(name: str) -> str:
    """Text of shader file ``name``."""
    return shader_path(name).read_text(encoding="utf-8")
