"""Generated shapes for the built-in demo and tests (trimesh.creation)."""

from __future__ import annotations

from ..core.errors import MeshError
from ..core.mesh import Mesh

DEMO_SHAPES = ("sphere", "torus", "box", "capsule")


def demo_mesh(name: str) -> Mesh:
    """A generated test shape by name: sphere (r=1), torus (R=1, r=0.35), box (1x1x1), capsule."""
    import trimesh

    if name == "sphere":
        tm = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    elif name == "torus":
        tm = trimesh.creation.torus(major_radius=1.0, minor_radius=0.35, major_sections=96, minor_sections=48)
    elif name == "box":
        tm = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    elif name == "capsule":
        tm = trimesh.creation.capsule(height=1.0, radius=0.4, count=[48, 48])
    else:
        raise MeshError(f"unknown demo shape {name!r} (choose from {', '.join(DEMO_SHAPES)})")
    return Mesh.from_arrays(tm.vertices, tm.faces)
