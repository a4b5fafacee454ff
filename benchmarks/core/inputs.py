"""What the core benchmark's parts share about their inputs: a mesh's size (the build and speed sections)."""

from __future__ import annotations

from pathlib import Path

#: The project's root (the core benchmark's parts run builds from here).
ROOT = Path(__file__).resolve().parents[2]


def mesh_extent(spec: str) -> tuple[float, int]:
    """``(largest extent, triangles)`` of the mesh ``spec`` (a path or a ``demo:`` name), as the CLI loads it."""
    from adf_addon.cli.commands import load_mesh

    mesh = load_mesh(spec)
    lo, hi = mesh.bounds
    return float((hi - lo).max()), int(len(mesh.faces))
