"""Blender's *Mesh to SDF Grid* (the bpy of .venv) at the voxel sizes of several ADF levels, in one bpy process.

    python -m benchmarks.tradeoff.blender MESH --levels 5,6,7 [--repeats N]

prints a JSON list, one entry per level: ``benchmarks.peers.blender_sdf_grid``'s
result (time, area ratio and Hausdorff distance of the meshed zero level vs
the input, active voxels) at voxel size = the ADF cube's edge / 2^L, plus
``grid_mem_bytes``: OpenVDB's own in-memory size of the grid (its
``file_mem_bytes`` statistic, written next to ``file_voxel_count`` when the
grid is saved): whole 8^3 leaf nodes (inactive voxels included), their masks
and the tree above them. ``active_voxels * 4`` is the bare value payload.

bpy is imported once per mesh (it takes seconds), so all levels share it.
The peer's voxel-count reader is wrapped (through its public VDB metadata reader)
to also read the memory statistic from the same temporary .vdb file.
"""

from __future__ import annotations

import argparse
import json
import sys


def run(spec: str, levels: list[int], repeats: int) -> list[dict]:
    """One peer measurement per level (voxel size = cube edge / 2^level)."""
    from adf_addon.cli.commands import load_mesh
    from adf_addon.core.build import cubic_domain
    from adf_addon.core.tolerance import tol

    from ..peers import blender_sdf_grid as peer

    mesh = load_mesh(spec)
    _, size = cubic_domain(mesh, tol.domain_padding)
    mem = {}
    count = peer._vdb_voxel_count

    def count_and_mem(path):
        mem["bytes"] = peer.vdb_int64_metadata(path, b"file_mem_bytes")
        return count(path)

    peer._vdb_voxel_count = count_and_mem
    out = []
    for level in levels:
        mem.clear()
        voxel = size / (1 << level)
        res = peer.mesh_to_sdf_grid(mesh.vertices, mesh.faces, voxel, band_width=3, repeats=repeats)
        res.update(level=level, voxels_across=1 << level, grid_mem_bytes=mem.get("bytes"),
                   value_bytes=4 * res["active_voxels"] if res.get("active_voxels") else None)
        out.append(res)
        print(f"  Mesh to SDF Grid L{level}: {res['seconds']:.2f}s area ratio {res['area_ratio']:.3g}",
              file=sys.stderr)
    return out


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh")
    ap.add_argument("--levels", required=True, help="comma-separated ADF levels")
    ap.add_argument("--repeats", type=int, default=1, help="timed evaluations; the best is reported")
    args = ap.parse_args(argv)
    print(json.dumps(run(args.mesh, [int(v) for v in args.levels.split(",")], args.repeats)))


if __name__ == "__main__":
    main(sys.argv[1:])
