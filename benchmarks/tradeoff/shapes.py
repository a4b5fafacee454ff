"""The meshes of the trade-off benchmark: the shared real meshes plus four generated shapes.

The shared meshes are read in place from ``ROOT.parent / 'shared' / 'meshes'``
(never copied). The generated shapes are written once per sweep as ``.obj``
files into a temporary folder, because every build and the Blender peer run
in their own processes and read files.

Each generated shape stresses one thing:

* ``sphere`` — smooth, constant curvature (error falls 4x per level);
* ``torus`` — smooth, with a hole (two curvatures);
* ``plate`` — a thin plate (2% of its width thick), tilted so its faces are
  not lattice planes: thinner than a coarse cell, the sign changes inside one
  cell;
* ``cylinder`` — sharp rims between flat caps and a curved side: the
  distance field has creases, so error falls only 2x per level there.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "meshes"
#: name -> file in SHARED.
REAL_MESHES = {
    "bunny": "stanford-bunny.obj",
    "spot": "spot.obj",
    "suzanne": "suzanne.obj",
    "teapot": "teapot.obj",
}
GENERATED = ("sphere", "torus", "plate", "cylinder")


def _generated(name: str):
    """A trimesh.Trimesh of a generated shape."""
    import trimesh

    if name == "sphere":
        return trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    if name == "torus":
        return trimesh.creation.torus(major_radius=1.0, minor_radius=0.35, major_sections=96, minor_sections=48)
    if name == "plate":
        tm = trimesh.creation.box(extents=(1.0, 1.0, 0.02))
        # Tilted about two axes: no face lies on a lattice plane.
        rot = trimesh.transformations.euler_matrix(np.radians(23.0), np.radians(-17.0), 0.0)
        tm.apply_transform(rot)
        return tm
    if name == "cylinder":
        return trimesh.creation.cylinder(radius=0.5, height=1.0, sections=64)
    raise ValueError(f"unknown generated shape {name!r}")


def mesh_paths(names, folder: Path) -> dict[str, str]:
    """name -> path of each mesh in ``names`` (real ones in place, generated ones written to ``folder``)."""
    out = {}
    for name in names:
        if name in REAL_MESHES:
            path = SHARED / REAL_MESHES[name]
            if not path.is_file():
                raise FileNotFoundError(f"shared mesh missing: {path}")
            out[name] = str(path)
        else:
            path = Path(folder) / f"{name}.obj"
            if not path.is_file():
                _generated(name).export(path)
            out[name] = str(path)
    return out
