"""Writing a triangle mesh to ``.obj`` / ``.ply`` / ``.stl`` — atomically, through trimesh."""

from __future__ import annotations

import os

import numpy as np

from ..core.errors import ADFError

MESH_SUFFIXES = (".obj", ".ply", ".stl")


def check_output_path(path: str, suffixes: tuple[str, ...]) -> str:
    """The absolute path, or :class:`ADFError` (wrong suffix, missing or read-only folder)."""
    path = os.path.abspath(os.fspath(path))
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in suffixes:
        raise ADFError(f"output {path} must end in {' or '.join(suffixes)}")
    folder = os.path.dirname(path)
    if not os.path.isdir(folder):
        raise ADFError(f"output folder does not exist: {folder}")
    if os.path.isdir(path):
        raise ADFError(f"cannot write to {path}: it is a folder")
    if not os.access(folder, os.W_OK) or (os.path.exists(path) and not os.access(path, os.W_OK)):
        raise ADFError(f"cannot write to {path}: permission denied")
    return path


def write_mesh(vertices: np.ndarray, faces: np.ndarray, path: str) -> int:
    """Write the mesh (format from the suffix) via a temporary file renamed into place; returns bytes."""
    import trimesh

    path = check_output_path(path, MESH_SUFFIXES)
    suffix = os.path.splitext(path)[1].lower()
    mesh = trimesh.Trimesh(vertices, faces, process=False, validate=False)
    tmp = f"{path}.tmp-{os.getpid()}{suffix}"
    try:
        mesh.export(tmp, file_type=suffix[1:])
        os.replace(tmp, path)
    except OSError as exc:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise ADFError(f"cannot write {path}: {exc.strerror or exc}") from None
    return os.path.getsize(path)
