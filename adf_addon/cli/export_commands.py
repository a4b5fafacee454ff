"""The ``mesh`` and ``vdb`` subcommands: the field out again, as a triangle mesh or an OpenVDB level set."""

from __future__ import annotations

import time

from ..core import storage
from ..export.mesh_check import check_mesh
from ..export.mesh_file import MESH_SUFFIXES, check_output_path, write_mesh
from ..export.to_mesh import DEFAULT_ADAPTIVITY, adf_to_mesh
from ..export.to_vdb import DEFAULT_HALF_WIDTH, adf_to_vdb
from .progress import ProgressBar


def register(sub) -> None:
    m = sub.add_parser("mesh", help="mesh an iso level of an ADF (watertight, adaptive)")
    m.add_argument("adf", help="ADF .npz")
    m.add_argument("-o", "--output", required=True, help="output mesh: .obj, .ply or .stl")
    m.add_argument("--iso", type=float, default=0.0,
                   help="level to mesh, mesh units (> 0: outer shell, < 0: inner shell; default 0)")
    m.add_argument("--iso-cells", type=float, default=None,
                   help="level in finest cells instead of mesh units (e.g. 2 = two cells outside)")
    m.add_argument("--adaptivity", type=float, default=DEFAULT_ADAPTIVITY,
                   help=f"0 (most triangles) .. 1 (fewest); default {DEFAULT_ADAPTIVITY}")
    m.add_argument("--json", action="store_true", help="print the result as JSON")
    m.set_defaults(func=mesh_command)

    v = sub.add_parser("vdb", help="write an ADF as an OpenVDB narrow-band level set (.vdb)")
    v.add_argument("adf", help="ADF .npz")
    v.add_argument("-o", "--output", required=True, help="output .vdb")
    v.add_argument("--half-width", type=float, default=DEFAULT_HALF_WIDTH,
                   help=f"band half-width in voxels (default {DEFAULT_HALF_WIDTH:g})")
    v.add_argument("--json", action="store_true", help="print the result as JSON")
    v.set_defaults(func=vdb_command)


def mesh_command(args) -> dict | None:
    t0 = time.perf_counter()
    check_output_path(args.output, MESH_SUFFIXES)  # before any work
    adf = storage.load(args.adf)
    iso = args.iso if args.iso_cells is None else args.iso_cells * adf.finest_cell
    bar = ProgressBar()
    try:
        vertices, faces = adf_to_mesh(adf, iso=iso, adaptivity=args.adaptivity, progress=bar)
    finally:
        bar.close()
    written = write_mesh(vertices, faces, args.output)
    checks = check_mesh(vertices, faces)
    result = {
        "output": args.output,
        "vertices": int(len(vertices)),
        "faces": int(len(faces)),
        "watertight": checks["watertight"],
        "manifold": checks["manifold"],
        "outward": checks["outward"],
        "iso": float(iso),
        "iso_cells": float(iso / adf.finest_cell),
        "adaptivity": float(args.adaptivity),
        "voxel_size": adf.finest_cell,
        "bytes": written,
        "seconds": time.perf_counter() - t0,
    }
    if args.json:
        return result
    print(f"{result['faces']:,} triangles, {result['vertices']:,} vertices at iso {iso:.6g} "
          f"({result['iso_cells']:.3g} cells); watertight {checks['watertight']}, manifold {checks['manifold']}; "
          f"{result['seconds']:.2f} s -> {args.output}")
    return None


def vdb_command(args) -> dict | None:
    check_output_path(args.output, (".vdb",))
    t0 = time.perf_counter()
    adf = storage.load(args.adf)
    bar = ProgressBar()
    try:
        info = adf_to_vdb(adf, args.output, half_width=args.half_width, progress=bar)
    finally:
        bar.close()
    info["seconds"] = time.perf_counter() - t0
    info["adf_bytes"] = adf.bytes_stored()["total"]
    if args.json:
        return info
    print(f"level set '{info['grid']}': voxel {info['voxel_size']:.6g}, {info['active_voxels']:,} active voxels, "
          f"{info['bytes']:,} bytes ({info['seconds']:.2f} s) -> {args.output}")
    return None
