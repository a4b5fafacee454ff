"""Blender peers of the outputs benchmark, run in their own ``bpy`` process (background mode).

    python benchmarks/outputs/blender_peers.py MESH --voxel-size H --vdb OURS.vdb --out MESHES.npz

At the same voxel size ``H`` (the ADF's finest cell), on the same input triangles:

* **Voxel Remesh** — the Remesh modifier in Voxel mode (adaptivity 0), Blender's one-click
  watertight remesh (OpenVDB level set of the mesh, then its zero level);
* **Mesh to SDF Grid → Grid to Mesh** — the Geometry Nodes pipeline (Blender 5.0), band 3,
  threshold 0, adaptivity 0 (the same tree as ``benchmarks/peers/blender_sdf_grid.py``,
  built here because this benchmark needs the output mesh, not only its statistics);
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
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(vertices))
    mesh.loops.add(faces.size)
    mesh.polygons.add(len(faces))
    mesh.vertices.foreach_set("co", vertices.astype(np.float32).ravel())
    mesh.loops.foreach_set("vertex_index", faces.astype(np.int32).ravel())
    mesh.polygons.foreach_set("loop_start", np.arange(0, faces.size, 3, dtype=np.int32))
    mesh.update(calc_edges=True)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def _triangles(mesh):
    if mesh is None:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), 0
    mesh.calc_loop_triangles()
    v = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", v)
    t = np.empty(len(mesh.loop_triangles) * 3, np.int32)
    mesh.loop_triangles.foreach_get("vertices", t)
    return v.reshape(-1, 3).astype(np.float64), t.reshape(-1, 3).astype(np.int64), len(mesh.polygons)


def _timed(bpy, obj, repeats):
    from benchmarks.peers.blender_sdf_grid import _evaluate

    seconds, geo = _evaluate(bpy, obj, repeats)
    return seconds, _triangles(geo.mesh)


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
    ng = bpy.data.node_groups.new("sdf_grid_to_mesh", "GeometryNodeTree")
    ng.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    ng.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    n_in, n_out = ng.nodes.new("NodeGroupInput"), ng.nodes.new("NodeGroupOutput")
    sdf = ng.nodes.new("GeometryNodeMeshToSDFGrid")
    sdf.inputs["Voxel Size"].default_value = h
    sdf.inputs["Band Width"].default_value = 3
    to_mesh = ng.nodes.new("GeometryNodeGridToMesh")
    to_mesh.inputs["Threshold"].default_value = 0.0
    to_mesh.inputs["Adaptivity"].default_value = 0.0
    ng.links.new(n_in.outputs["Geometry"], sdf.inputs["Mesh"])
    ng.links.new(sdf.outputs["SDF Grid"], to_mesh.inputs["Grid"])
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
    v, f, _ = _triangles(evaluated.to_mesh())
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
