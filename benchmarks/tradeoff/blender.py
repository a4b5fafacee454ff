"""Blender's *Mesh to SDF Grid* and OpenVDB's mesh-to-level-set at the voxel sizes of several ADF levels, in one
bpy process.

    python -m benchmarks.tradeoff.blender MESH --levels 5,6,7 [--repeats N] [--points N]

prints a JSON document ``{"blender": [...], "field_peers": [...]}``:

* ``blender``: one entry per level, ``benchmarks.peers.blender_sdf_grid``'s result (time, area ratio and
  Hausdorff distance of the meshed zero level vs the input, active voxels) at voxel size = the ADF
  cube's edge / 2^L, plus ``grid_mem_bytes``: OpenVDB's own in-memory size of the grid (its
  ``file_mem_bytes`` statistic, written next to ``file_voxel_count`` when the grid is saved): whole 8^3
  leaf nodes (inactive voxels included), their masks and the tree above them. ``active_voxels * 4`` is
  the bare value payload.
* ``field_peers``: per level and peer (``mesh_to_sdf_grid``: the node's grid read back from its
  ``.vdb``; ``openvdb``: ``FloatGrid.createLevelSetFromPolygons`` of the bundled module, timed here,
  half width 3 voxels as the node's band), ``seconds`` (the node's SDF-only time) and ``error``: the grid
  sampled trilinearly against the exact signed distance at fresh points within two voxels of the
  surface (``benchmarks.peers.field_error``), measured as our rows' band error is.

bpy is imported once per mesh (it takes seconds), so all levels share it.
The peer's voxel-count reader is wrapped (through its public VDB metadata reader)
to also read the memory statistic from the same temporary .vdb file.
"""

from __future__ import annotations

import argparse
import json
import sys


def _node_grid_error(distance, width: float, points: int):
    """``on_grid`` for the node: its saved grid, sampled against the exact field."""
    from ..peers import field_error as fe

    def read(path):
        grid = fe.read_float_grid(path)
        return fe.band_error(lambda p: fe.sample_grid(grid, p), distance, width, points)

    return read


def run(spec: str, levels: list[int], repeats: int, points: int = 20_000) -> dict:
    """One measurement of each peer per level (voxel size = cube edge / 2^level)."""
    from adf_addon.cli.commands import load_mesh
    from adf_addon.core import SignedDistance
    from adf_addon.core.build import cubic_domain
    from adf_addon.core.tolerance import tol

    from ..peers import blender_sdf_grid as peer
    from ..peers import field_error as fe

    mesh = load_mesh(spec)
    distance = SignedDistance(mesh)
    _, size = cubic_domain(mesh, tol.domain_padding)
    mem = {}
    count = peer._vdb_voxel_count

    def count_and_mem(path):
        mem["bytes"] = peer.vdb_int64_metadata(path, b"file_mem_bytes")
        return count(path)

    peer._vdb_voxel_count = count_and_mem
    nodes, fields = [], []
    for level in levels:
        mem.clear()
        voxel = size / (1 << level)
        res = peer.mesh_to_sdf_grid(mesh.vertices, mesh.faces, voxel, band_width=3, repeats=repeats,
                                    on_grid=_node_grid_error(distance, 2.0 * voxel, points))
        field = res.pop("on_grid")
        res.update(level=level, voxels_across=1 << level, grid_mem_bytes=mem.get("bytes"),
                   value_bytes=4 * res["active_voxels"] if res.get("active_voxels") else None)
        nodes.append(res)
        fields.append({"peer": "mesh_to_sdf_grid", "level": level, "voxel_size": voxel,
                       "seconds": res["seconds_sdf_only"], "error": {"band": field},
                       "grid_mem_bytes": mem.get("bytes")})
        grid, seconds = fe.openvdb_level_set(mesh.vertices, mesh.faces, voxel, half_width=3.0, repeats=repeats)
        error = fe.band_error(lambda p, g=grid: fe.sample_grid(g, p), distance, 2.0 * voxel, points)
        fields.append({"peer": "openvdb", "level": level, "voxel_size": voxel, "seconds": seconds,
                       "error": {"band": error}, "grid_mem_bytes": int(grid.memUsage()),
                       "active_voxels": int(grid.activeVoxelCount())})
        print(f"  L{level}: Mesh to SDF Grid {res['seconds_sdf_only']:.2f}s band max {field and field['max']:.3g};"
              f" OpenVDB {seconds:.2f}s band max {error['max']:.3g}", file=sys.stderr)
    return {"blender": nodes, "field_peers": fields}


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh")
    ap.add_argument("--levels", required=True, help="comma-separated ADF levels")
    ap.add_argument("--repeats", type=int, default=1, help="timed evaluations; the best is reported")
    ap.add_argument("--points", type=int, default=20_000, help="band points of each error measurement")
    args = ap.parse_args(argv)
    print(json.dumps(run(args.mesh, [int(v) for v in args.levels.split(",")], args.repeats, args.points)))


if __name__ == "__main__":
    main(sys.argv[1:])
