"""One ADF build in a fresh process, for the core benchmark: prints one JSON row.

Usage: ``python -m benchmarks.core.run_one MESH KIND LEVEL ERROR [--reference] [--no-error] [--subdivide=N]``
where MESH is a file or ``demo:NAME``; ``--reference`` computes every sign
with the winding number (``SignedDistance(sign_inheritance=False)``, the
builder before sign inheritance), ``--no-error`` skips the error measurement
(speed runs), ``--subdivide=N`` subdivides the mesh N times by midpoints first (trimesh, in memory,
float64: the large-input benchmark). Peak memory is the process's peak RSS minus its RSS after the
mesh and the distance trees were loaded, so it is the build's own.
"""

from __future__ import annotations

import json
import resource
import sys
import time

from ..common.memory import rss_mb


def main(argv: list[str]) -> None:
    from adf_addon.cli.commands import load_mesh
    from adf_addon.core import BuildParams, SignedDistance, build
    from adf_addon.core.stats import measure_error, summary

    flags = {a for a in argv if a.startswith("--")}
    argv = [a for a in argv if not a.startswith("--")]
    spec, kind, level, error = argv[0], argv[1], int(argv[2]), float(argv[3])
    mesh = load_mesh(spec)
    subdivide = [int(a.split("=", 1)[1]) for a in flags if a.startswith("--subdivide=")]
    if subdivide:
        # In memory, float64: a file would round the midpoints to its own precision (PLY: float32).
        import trimesh

        from adf_addon.core import Mesh

        v, f = mesh.vertices, mesh.faces
        for _ in range(subdivide[0]):
            v, f = trimesh.remesh.subdivide(v, f)
        mesh = Mesh.from_arrays(v, f)
    distance = SignedDistance(mesh, sign_inheritance="--reference" not in flags)
    base = rss_mb()
    t0 = time.perf_counter()
    adf = build(mesh, BuildParams(kind=kind, max_level=level, error=error), distance=distance)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    if "--no-error" not in flags:
        adf.info["error"] = measure_error(adf, distance, n_points=50_000)
    row = summary(adf)
    row.update(
        mesh=spec,
        build_wall_seconds=wall,
        peak_build_mb=peak - base,
        faces=int(len(mesh.faces)),
        engine="reference" if "--reference" in flags else "inherit",
        sign_inherited=adf.info.get("sign_inherited"),
        winding_queries=distance.winding_queries,
    )
    print(json.dumps(row))


if __name__ == "__main__":
    main(sys.argv[1:])
