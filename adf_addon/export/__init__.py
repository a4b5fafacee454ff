"""The field leaves the add-on: ADF → triangle mesh, ADF → OpenVDB level set (.vdb).

OpenVDB ``tools/``-style: one self-contained module per operation, each with
one entry function and its options:

* :func:`.to_mesh.adf_to_mesh` — a watertight, adaptive triangle mesh of any iso level;
* :func:`.to_vdb.adf_to_vdb` — a float level-set grid written as ``.vdb``.

Both go through :mod:`.band` (the ADF's values on its finest lattice near a
level, pure numpy) and :mod:`.level_set` (that band as an OpenVDB grid, whose
voxel ``ijk`` *is* the ADF's lattice point ``ijk``). The OpenVDB Python
module is Blender's own, found by :mod:`.openvdb_module`; nothing here
imports bpy.
"""

from .to_mesh import EmptyMeshError, adf_to_mesh
from .to_vdb import adf_to_vdb

__all__ = ["EmptyMeshError", "adf_to_mesh", "adf_to_vdb"]
