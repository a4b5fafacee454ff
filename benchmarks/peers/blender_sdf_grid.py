"""Benchmark peer: Blender's built-in *Mesh to SDF Grid* geometry node (OpenVDB).

What it measures
    The wall time Blender (``bpy`` module, background mode) needs to evaluate a
    Geometry Nodes modifier ``Group Input -> Mesh to SDF Grid -> Grid to Mesh
    (threshold 0) -> Group Output`` on a triangle mesh, plus how faithful the
    meshed zero level set is to the input (area ratio, Hausdorff distance).

How
    The mesh is built with ``foreach_set`` (no per-vertex Python loops), the node
    group uses ``GeometryNodeMeshToSDFGrid`` (inputs *Voxel Size*, *Band Width*)
    and ``GeometryNodeGridToMesh`` (*Threshold* 0, *Adaptivity* 0).  Each repeat
    tags the object's data (``obj.update_tag(refresh={'DATA'})``) so that
    ``depsgraph.update()`` re-runs the modifier; that call plus fetching the
    evaluated geometry is timed and the best of ``repeats`` is reported.  The time
    includes Blender's small fixed cost of re-evaluating the (copy-on-write) input
    mesh.  ``seconds_sdf_only`` comes from a second configuration of the same tree,
    ``Mesh to SDF Grid -> Store Named Grid -> Group Output``, whose output volume
    forces the grid to be built without meshing it; Grid to Mesh costs roughly
    ``seconds - seconds_sdf_only``.  Blender exposes no voxel-count node, so
    ``active_voxels`` is read from the ``file_voxel_count`` statistic OpenVDB
    writes when the evaluated grid is saved to a ``.vdb`` file (outside timing).

Shapes
    ``vertices`` (V, 3) float64, ``faces`` (F, 3) int64 triangle indices.

Accuracy metrics (libigl ``AABB.squared_distance``): ``hausdorff_out_to_in`` is the
max distance from output vertices to the input triangles, ``hausdorff_in_to_out``
the max distance from input vertices to the output triangles (vertex-sampled
one-sided distances), ``hausdorff`` their maximum.  With an empty output these
are None / inf / inf.
"""

import os
import struct
import tempfile
import time

import numpy as np


def _tri_area(v, f):
    """Total area of triangles f (T, 3) over vertices v (N, 3)."""
    if len(f) == 0:
        return 0.0
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())


def _one_sided(src_pts, dst_v, dst_f):
    """Max distance from points src_pts (P, 3) to the triangle mesh (dst_v, dst_f)."""
    import igl

    tree = igl.AABB()
    tree.init(dst_v, dst_f)
    sq, _, _ = tree.squared_distance(dst_v, dst_f, src_pts)
    return float(np.sqrt(sq.max()))


def vdb_int64_metadata(path, key: bytes):
    """Sum of the int64 metadata values named ``key`` in a .vdb file (one per grid), or None."""
    with open(path, "rb") as fh:
        data = fh.read()
    total, pos = 0, 0
    found = False
    while (pos := data.find(key, pos)) >= 0:
        pos += len(key)
        (tlen,) = struct.unpack_from("<I", data, pos)
        tname = data[pos + 4 : pos + 4 + tlen]
        (vlen,) = struct.unpack_from("<I", data, pos + 4 + tlen)
        if tname == b"int64" and vlen == 8:
            total += struct.unpack_from("<q", data, pos + 8 + tlen)[0]
            found = True
    return total if found else None


def _vdb_voxel_count(path):
    """Sum of the int64 ``file_voxel_count`` metadata values in a .vdb file, or None."""
    return vdb_int64_metadata(path, b"file_voxel_count")


def mesh_object(bpy, mesh_name: str, obj_name: str, vertices, faces, calc_edges: bool = False):
    """A new object of a new mesh, linked to the scene: (V, 3) ``vertices`` and (F, 3) triangle ``faces``
    written with ``foreach_set`` (float32 / int32, no per-vertex Python loop); edges only with ``calc_edges``."""
    mesh = bpy.data.meshes.new(mesh_name)
    mesh.vertices.add(len(vertices))
    mesh.loops.add(faces.size)
    mesh.polygons.add(len(faces))
    mesh.vertices.foreach_set("co", vertices.astype(np.float32).ravel())
    mesh.loops.foreach_set("vertex_index", faces.astype(np.int32).ravel())
    mesh.polygons.foreach_set("loop_start", np.arange(0, faces.size, 3, dtype=np.int32))
    mesh.update(calc_edges=calc_edges)
    obj = bpy.data.objects.new(obj_name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def mesh_triangles(mesh):
    """``(vertices (V, 3) float64, loop triangles (T, 3) int64, polygon count)`` of a mesh; empty for None."""
    if mesh is None:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), 0
    mesh.calc_loop_triangles()
    v = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", v)
    t = np.empty(len(mesh.loop_triangles) * 3, np.int32)
    mesh.loop_triangles.foreach_get("vertices", t)
    return v.reshape(-1, 3).astype(np.float64), t.reshape(-1, 3).astype(np.int64), len(mesh.polygons)


def sdf_grid_to_mesh_tree(bpy, name: str, voxel_size: float, band_width: float):
    """A new Geometry Nodes tree ``Group Input -> Mesh to SDF Grid -> Grid to Mesh`` (threshold 0,
    adaptivity 0), the Group Output not linked yet; returns ``(tree, sdf node, grid-to-mesh node, output node)``."""
    ng = bpy.data.node_groups.new(name, "GeometryNodeTree")
    ng.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    ng.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    n_in, n_out = ng.nodes.new("NodeGroupInput"), ng.nodes.new("NodeGroupOutput")
    sdf = ng.nodes.new("GeometryNodeMeshToSDFGrid")
    sdf.inputs["Voxel Size"].default_value = voxel_size
    sdf.inputs["Band Width"].default_value = band_width
    to_mesh = ng.nodes.new("GeometryNodeGridToMesh")
    to_mesh.inputs["Threshold"].default_value = 0.0
    to_mesh.inputs["Adaptivity"].default_value = 0.0
    ng.links.new(n_in.outputs["Geometry"], sdf.inputs["Mesh"])
    ng.links.new(sdf.outputs["SDF Grid"], to_mesh.inputs["Grid"])
    return ng, sdf, to_mesh, n_out


def _evaluate(bpy, obj, repeats):
    """Best wall time of re-evaluating obj's modifier stack, and the last GeometrySet."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    best, geo = float("inf"), None
    for _ in range(max(1, repeats)):
        obj.update_tag(refresh={"DATA"})
        t0 = time.perf_counter()
        depsgraph.update()
        geo = bpy.types.GeometrySet.from_evaluated_object(obj.evaluated_get(depsgraph))
        best = min(best, time.perf_counter() - t0)
    return best, geo


def mesh_to_sdf_grid(vertices, faces, voxel_size, band_width=3, repeats=1, on_grid=None) -> dict:
    """Run Blender's Mesh to SDF Grid + Grid to Mesh on (vertices, faces); see module docstring.

    ``on_grid(vdb_path)``: called with the saved SDF grid's ``.vdb`` file (outside timing) before it is
    removed; what it returns is the result's ``on_grid``.
    """
    import bpy

    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    obj = mesh_object(bpy, "sdf_peer_mesh", "sdf_peer_obj", vertices, faces)
    mesh = obj.data

    ng, sdf, to_mesh, n_out = sdf_grid_to_mesh_tree(bpy, "sdf_peer_nodes", voxel_size, band_width)
    store = ng.nodes.new("GeometryNodeStoreNamedGrid")  # SDF-only branch (FLOAT grid)
    store.inputs["Name"].default_value = "sdf"
    ng.links.new(sdf.outputs["SDF Grid"], store.inputs["Grid"])
    obj.modifiers.new("sdf_peer_mod", "NODES").node_group = ng

    vdb_path, extra = None, None
    try:
        # SDF only: output the stored grid as a volume.
        ng.links.new(store.outputs["Volume"], n_out.inputs["Geometry"])
        sdf_seconds, geo = _evaluate(bpy, obj, repeats)
        if geo.volume is None or len(geo.volume.grids) == 0:
            sdf_seconds, active = None, None
        else:
            fd, vdb_path = tempfile.mkstemp(suffix=".vdb")
            os.close(fd)
            active = _vdb_voxel_count(vdb_path) if geo.volume.grids.save(vdb_path) else None
            extra = on_grid(vdb_path) if on_grid is not None and active is not None else None

        # Full pipeline: SDF grid meshed at its zero level.
        ng.links.new(to_mesh.outputs["Mesh"], n_out.inputs["Geometry"])
        seconds, geo = _evaluate(bpy, obj, repeats)
        ov, otri, n_faces = mesh_triangles(geo.mesh)
    finally:
        bpy.data.objects.remove(obj)
        bpy.data.meshes.remove(mesh)
        bpy.data.node_groups.remove(ng)
        if vdb_path:
            os.remove(vdb_path)

    in_area, out_area = _tri_area(vertices, faces), _tri_area(ov, otri)
    if len(otri):
        h_oi = _one_sided(ov, vertices, faces)
        h_io = _one_sided(vertices, ov, otri)
    else:
        h_oi, h_io = None, float("inf")
    return {
        "seconds": seconds,
        "seconds_sdf_only": sdf_seconds,
        "voxel_size": float(voxel_size),
        "band_width": int(band_width),
        "out_vertices": len(ov),
        "out_faces": n_faces,
        "out_triangles": len(otri),
        "out_area": out_area,
        "input_area": in_area,
        "area_ratio": out_area / in_area if in_area > 0 else None,
        "hausdorff": float("inf") if h_oi is None else max(h_oi, h_io),
        "hausdorff_out_to_in": h_oi,
        "hausdorff_in_to_out": h_io,
        "active_voxels": active,
        "blender_version": bpy.app.version_string,
        "on_grid": extra,
    }


if __name__ == "__main__":
    import argparse
    import json

    import trimesh

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh")
    ap.add_argument("--voxels", type=int, default=256, help="voxels across the largest bbox extent x 1.1")
    ap.add_argument("--band", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    tm = trimesh.load(args.mesh, process=False, force="mesh")
    h = float(np.max(tm.extents)) * 1.1 / args.voxels
    print(json.dumps(mesh_to_sdf_grid(tm.vertices, tm.faces, h, args.band, args.repeats), indent=2))
