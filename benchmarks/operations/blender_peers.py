"""Blender's peers of the field operations, in one bpy process: SDF grid nodes and the Exact mesh boolean.

    python -m benchmarks.operations.blender_peers JOB.json

``JOB.json`` lists jobs, each with its operands as ``.npz`` files (``vertices`` (V, 3), ``faces`` (F, 3)):

* ``{"kind": "sdf", "operation": ..., "operands": [...], "voxel": h, "out": "X.vdb", ...}``: a Geometry
  Nodes tree of *Mesh to SDF Grid* per operand (voxel size ``h``, band ``band`` voxels) feeding the
  operation — ``union`` / ``intersection`` / ``difference`` (*SDF Grid Boolean*), ``offset`` (*SDF Grid
  Offset*, ``distance``), ``shell`` (inward: the grid minus its offset by ``-thickness``), ``fillet``
  (a union, then *SDF Grid Fillet* with ``iterations``) — stored as a grid and saved to ``out``. Timed:
  the modifier's evaluation (the operands' SDF grids included), best of ``repeats``.
* ``{"kind": "exact_boolean", "operation": ..., "operands": [A, B], "out": "X.npz"}``: the Boolean
  modifier with the *Exact* solver, its result mesh written to ``out``.

Prints one JSON list: per job ``seconds`` (and for grids ``grid_mem_bytes``, OpenVDB's in-memory size
from the saved file's statistics, and ``active_voxels``).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from ..peers.blender_sdf_grid import mesh_object, mesh_triangles, vdb_int64_metadata

BOOLEAN = {"union": "UNION", "intersection": "INTERSECT", "difference": "DIFFERENCE"}


def _operand_objects(bpy, paths):
    objects = []
    for i, path in enumerate(paths):
        with np.load(path) as a:
            objects.append(mesh_object(bpy, f"operand{i}", f"operand{i}", a["vertices"], a["faces"], calc_edges=True))
    return objects


def _sdf_tree(bpy, job, objects):
    ng = bpy.data.node_groups.new("ops", "GeometryNodeTree")
    ng.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    out = ng.nodes.new("NodeGroupOutput")
    grids = []
    for obj in objects:
        info = ng.nodes.new("GeometryNodeObjectInfo")
        info.inputs["Object"].default_value = obj
        info.transform_space = "ORIGINAL"
        sdf = ng.nodes.new("GeometryNodeMeshToSDFGrid")
        sdf.inputs["Voxel Size"].default_value = job["voxel"]
        sdf.inputs["Band Width"].default_value = job.get("band", 3)
        ng.links.new(info.outputs["Geometry"], sdf.inputs["Mesh"])
        grids.append(sdf.outputs["SDF Grid"])
    op = job["operation"]

    def boolean(kind, a, b):
        node = ng.nodes.new("GeometryNodeSDFGridBoolean")
        node.operation = kind
        names = [i.name for i in node.inputs if i.enabled]
        if "Grid 1" in names:  # difference: the first grid minus the second
            ng.links.new(a, node.inputs["Grid 1"])
            ng.links.new(b, node.inputs["Grid 2"])
        else:  # union, intersection: one multi-input socket
            target = next(i for i in node.inputs if i.enabled)
            ng.links.new(a, target)
            ng.links.new(b, target)
        return node.outputs["Grid"]

    if op in BOOLEAN:
        result = grids[0]
        for g in grids[1:]:
            result = boolean(BOOLEAN[op], result, g)
    elif op == "fillet":
        result = grids[0]
        for g in grids[1:]:
            result = boolean("UNION", result, g)
        fillet = ng.nodes.new("GeometryNodeSDFGridFillet")
        fillet.inputs["Iterations"].default_value = int(job["iterations"])
        ng.links.new(result, fillet.inputs["Grid"])
        result = fillet.outputs["Grid"]
    elif op in ("offset", "shell"):
        off = ng.nodes.new("GeometryNodeSDFGridOffset")
        off.inputs["Distance"].default_value = job["distance"] if op == "offset" else -job["thickness"]
        ng.links.new(grids[0], off.inputs["Grid"])
        result = off.outputs["Grid"] if op == "offset" else boolean("DIFFERENCE", grids[0], off.outputs["Grid"])
    else:
        raise ValueError(f"unknown operation {op!r}")
    store = ng.nodes.new("GeometryNodeStoreNamedGrid")
    store.inputs["Name"].default_value = "sdf"
    ng.links.new(result, store.inputs["Grid"])
    ng.links.new(store.outputs["Volume"], out.inputs["Geometry"])
    return ng


def _host(bpy):
    return mesh_object(bpy, "host", "host", np.zeros((0, 3)), np.zeros((0, 3), np.int64))


def run_sdf(bpy, job) -> dict:
    objects = _operand_objects(bpy, job["operands"])
    host = _host(bpy)
    ng = _sdf_tree(bpy, job, objects)
    host.modifiers.new("ops", "NODES").node_group = ng
    depsgraph = bpy.context.evaluated_depsgraph_get()
    best, geo = float("inf"), None
    for _ in range(max(1, job.get("repeats", 1))):
        host.update_tag(refresh={"DATA"})
        t0 = time.perf_counter()
        depsgraph.update()
        geo = bpy.types.GeometrySet.from_evaluated_object(host.evaluated_get(depsgraph))
        best = min(best, time.perf_counter() - t0)
    if geo.volume is None or len(geo.volume.grids) == 0 or not geo.volume.grids.save(job["out"]):
        return {"seconds": best, "error": "no grid"}
    return {"seconds": best, "grid_mem_bytes": vdb_int64_metadata(job["out"], b"file_mem_bytes"),
            "active_voxels": vdb_int64_metadata(job["out"], b"file_voxel_count")}


def run_exact_boolean(bpy, job) -> dict:
    a, b = _operand_objects(bpy, job["operands"])
    mod = a.modifiers.new("boolean", "BOOLEAN")
    mod.operation = BOOLEAN[job["operation"]]
    mod.solver = "EXACT"
    mod.object = b
    b.hide_set(True)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    t0 = time.perf_counter()
    depsgraph.update()
    mesh = a.evaluated_get(depsgraph).to_mesh()
    seconds = time.perf_counter() - t0
    v, t, _ = mesh_triangles(mesh)
    np.savez(job["out"], vertices=v, faces=t)
    return {"seconds": seconds, "triangles": int(len(t))}


def main(argv) -> None:
    import bpy

    jobs = json.loads(open(argv[0]).read())
    out = []
    for job in jobs:
        bpy.ops.wm.read_homefile(use_empty=True)
        out.append(run_sdf(bpy, job) if job["kind"] == "sdf" else run_exact_boolean(bpy, job))
        print(f"  {job['kind']} {job['operation']}: {out[-1]['seconds']:.2f} s", file=sys.stderr)
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1:])
