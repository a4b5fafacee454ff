"""Measure probes per query and bytes per leaf of every layout: ``python -m adf_addon.gpu.probe_report``.

For each mesh and level it builds a surface ADF, packs it in every layout and
prints one Markdown row: mean (and max) probes of fresh queries at uniform
random points (resume level 1) and of the queries along sphere-traced camera
rays (Algorithm 4.1, resume level carried along the ray), and GPU bytes per leaf.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ..core import BuildParams, Mesh, build
from .pack import pack
from .query_model import query
from .rays import camera_rays, trace

#: (label, layout, pack keyword arguments) measured per ADF.
VARIANTS = (
    ("hash (seed)", "hash", {}),
    ("hash_opt", "hash_opt", {}),
    ("grid G=6", "grid", {"grid_level": 6}),
    ("grid G=7", "grid", {"grid_level": 7}),
)


def _mesh(name: str) -> Mesh:
    if name == "torus":
        import trimesh

        m = trimesh.creation.torus(1.0, 0.3)
        return Mesh.from_arrays(m.vertices, m.faces)
    return Mesh.from_file(Path(name))


def measure(mesh: Mesh, label: str, level: int, rays: int = 4000, points: int = 100_000,
            error: float = 1e-4, seed: int = 0) -> list[str]:
    """Markdown rows (one per variant) for a surface ADF of ``mesh`` at ``level``."""
    adf = build(mesh, BuildParams(kind="surface", max_level=level, error=error))
    origins, dirs = camera_rays(rays, seed)
    u = np.random.default_rng(seed).random((points, 3))
    rows = []
    for name, layout, kwargs in VARIANTS:
        if kwargs.get("grid_level", 0) > level:
            continue
        t0 = time.perf_counter()
        pk = pack(adf, layout=layout, **kwargs)
        seconds = time.perf_counter() - t0
        rnd = query(pk, u, 1).probes
        traced = trace(pk, adf.size, origins, dirs, epsilon=0.1 * adf.finest_cell)
        pr = traced["probes"]
        rows.append(
            f"| {label} | {level} | {adf.leaf_count} | {name} | {rnd.mean():.2f} ({rnd.max()}) | "
            f"{pr.mean():.2f} ({pr.max()}) | {pk.stats['bytes_per_leaf']:.1f} | {pk.bytes['total'] / 2**20:.1f} | "
            f"{seconds:.2f} |"
        )
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("meshes", nargs="*", default=["torus"], help="mesh files, or 'torus'")
    parser.add_argument("--levels", default="6,7,8")
    parser.add_argument("--rays", type=int, default=4000)
    args = parser.parse_args(argv)
    print("| mesh | L | leaves | layout | probes random (max) | probes rays (max) | B/leaf | MiB | pack s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in args.meshes:
        mesh = _mesh(name)
        for level in map(int, args.levels.split(",")):
            for row in measure(mesh, Path(name).stem, level, rays=args.rays):
                print(row, flush=True)


if __name__ == "__main__":
    main()
