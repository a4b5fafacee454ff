"""Blender peers of the outputs benchmark, run in their own ``bpy`` process (background mode).

    python benchmarks/outputs/blender_peers.py MESH --voxel-size H --vdb OURS.vdb --out MESHES.npz

At the same voxel size ``H`` (the ADF's finest cell), on the same input triangles:

* **Voxel Remesh** — the Remesh modifier in Voxel mode (adaptivity 0), Blender's one-click
  watertight remesh (OpenVDB level set of the mesh, then its zero level);
* **Mesh to SDF Grid → Grid to Mesh** — the Geometry Nodes pipeline (Blender 5.0), band 3,
  threshold 0, adaptivity 0 (the tree of ``benchmarks/peers/blender_sdf_grid.py``,
  ``sdf_grid_to_mesh_tree``, used here with its mesh as the output because this benchmark needs the
  output mesh, not only its statistics);
* **our .vdb as a Blender Volume** — the file loaded by a Volume data-block, meshed by the
  Volume to Mesh modifier (threshold 0, adaptivity 0): its bounds against the input's.

Times are the best of ``--repeats`` re-evaluations of the modifier stack (the peer module's
``_evaluate``). Prints one JSON document; the output meshes go to ``--out``
(``<name>_v`` (V, 3) float64, ``<name>_f`` (F, 3) int64).
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def _mesh_object(bpy, name, vertices, faces):
    from benchmarks.peers.blender_sdf_grid import mesh_object

    return mesh_object(bpy, name, name, vertices, faces, calc_edges=True)


def _timed(bpy, obj, repeats):
    from benchmarks.peers.blender_sdf_grid import _evaluate, mesh_triangles

    seconds, geo = _evaluate(bpy, obj, repeats)
    return seconds, mesh_triangles(geo.mesh)


def voxel_remesh(bpy, vertices, faces, h, repeats):
    obj = _mesh_object(bpy, "voxel_remesh_in", vertices, faces)
    mod = obj.modifiers.new("remesh", "REMESH")
    mod.mode = "VOXEL"
    mod.voxel_size = h
    mod.adaptivity = 0.0
    seconds, (v, f, polygons) = _timed(bpy, obj, repeats)
    bpy.data.objects.remove(obj)
    return {"seconds": seconds, "polygons": polygons, "triangles": len(f)}, (v, f)


def sdf_grid_to_mesh(bpy, vertices, faces, h, repeats):
    obj = _mesh_object(bpy, "sdf_grid_in", vertices, faces)
    from benchmarks.peers.blender_sdf_grid import sdf_grid_to_mesh_tree

    ng, _, to_mesh, n_out = sdf_grid_to_mesh_tree(bpy, "sdf_grid_to_mesh", h, 3)
    ng.links.new(to_mesh.outputs["Mesh"], n_out.inputs["Geometry"])
    obj.modifiers.new("sdf", "NODES").node_group = ng
    seconds, (v, f, polygons) = _timed(bpy, obj, repeats)
    bpy.data.objects.remove(obj)
    bpy.data.node_groups.remove(ng)
    return {"seconds": seconds, "polygons": polygons, "triangles": len(f)}, (v, f)


def our_volume(bpy, vdb_path, vertices, h):
    """Our .vdb loaded as a Volume object, meshed by Blender's Volume to Mesh; bounds vs the input."""
    from adf_addon.export.to_vdb import GRID_NAME

    volume = bpy.data.volumes.new("ours")
    volume.filepath = vdb_path
    loaded = bool(volume.grids.load())
    vol_obj = bpy.data.objects.new("ours", volume)
    bpy.context.scene.collection.objects.link(vol_obj)
    holder = bpy.data.objects.new("ours_mesh", bpy.data.meshes.new("ours_mesh"))
    bpy.context.scene.collection.objects.link(holder)
    mod = holder.modifiers.new("v2m", "VOLUME_TO_MESH")
    mod.object = vol_obj
    mod.grid_name = GRID_NAME
    mod.threshold = 0.0
    mod.adaptivity = 0.0
    mod.resolution_mode = "GRID"
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = holder.evaluated_get(depsgraph)
    from benchmarks.peers.blender_sdf_grid import mesh_triangles

    v, f, _ = mesh_triangles(evaluated.to_mesh())
    evaluated.to_mesh_clear()
    box = np.array([c[:] for c in vol_obj.bound_box])
    lo, hi = vertices.min(0), vertices.max(0)
    return {
        "loaded": loaded,
        "grids": [g.name for g in volume.grids],
        "volume_to_mesh_bounds_error_voxels": float(max(np.abs(v.min(0) - lo).max(), np.abs(v.max(0) - hi).max()) / h)
        if len(v) else None,
        "bound_box_grown_voxels": [((lo - box.min(0)) / h).tolist(), ((box.max(0) - hi) / h).tolist()],
        "triangles": len(f),
    }, (v, f)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh")
    ap.add_argument("--voxel-size", type=float, required=True)
    ap.add_argument("--vdb", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    from adf_addon.core import Mesh

    mesh = Mesh.from_file(args.mesh)
    import bpy

    bpy.ops.wm.read_homefile(use_empty=True)
    h = args.voxel_size
    out, meshes = {"blender_version": bpy.app.version_string}, {}
    for name, fn in (("voxel_remesh", voxel_remesh), ("sdf_grid_to_mesh", sdf_grid_to_mesh)):
        out[name], meshes[name] = fn(bpy, mesh.vertices, mesh.faces, h, args.repeats)
    out["our_volume"], meshes["our_volume"] = our_volume(bpy, args.vdb, mesh.vertices, h)
    np.savez(args.out, **{f"{k}_v": v for k, (v, f) in meshes.items()}, **{f"{k}_f": f for k, (v, f) in meshes.items()})
    print(json.dumps(out))


if __name__ == "__main__":
    main()
