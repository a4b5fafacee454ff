"""A large input, same run: the bunny subdivided twice (about 1.1 M triangles) at level 9, beside the node.

    python -m benchmarks.large_input [--quick] [--rounds N] [--baseline REV] [--out DIR]

The issue's figure: a level-9 surface ADF of the Stanford bunny subdivided twice (trimesh's midpoint
``subdivide``, 1,111,216 triangles) at the core benchmark's threshold (``benchmarks/core``) takes at
most 2.5x Blender's *Mesh to SDF Grid* at the same voxel size (512 voxels across the padded box, band 3,
*SDF only*, best of 3: ``benchmarks/peers/blender_sdf_grid.py``), same run, with a peak memory no
higher than before. Our build runs in a fresh process (``benchmarks.core.run_one``: the build's wall
time with the distance trees built before it, and the peak RSS above the process once the mesh and
trees are loaded); so does the node. ``--baseline REV`` also builds with the project at git revision
REV (a temporary worktree), in the same rounds, so time and memory before and after a change are
measured side by side. Rounds alternate the order of the runs; figures are medians over rounds.

``--quick`` (the tests): Suzanne subdivided once at level 5, one round, no baseline.

Writes ``large-input[-quick].json`` and ``.md`` into ``--out`` (default ``docs/benchmarks``).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..common.arguments import provenance
from ..common.json_run import run_json
from ..common.report_files import write_report
from ..core.benchmark import RELATIVE_ERROR
from ..tradeoff.shapes import ROOT, SHARED

#: The bar: our build over the node's SDF-only time.
BAR = 2.5


def subdivided(name: str, times: int, folder: Path) -> tuple[Path, int, float]:
    """``(path, faces, extent)``: ``name`` from the shared meshes subdivided ``times`` by midpoints, as PLY."""
    import trimesh

    tm = trimesh.load(SHARED / name, process=False, force="mesh")
    v, f = np.asarray(tm.vertices), np.asarray(tm.faces)
    for _ in range(times):
        v, f = trimesh.remesh.subdivide(v, f)
    path = folder / f"{Path(name).stem}-subdivided-{times}.ply"
    trimesh.Trimesh(v, f, process=False).export(path)
    return path, int(len(f)), float((v.max(axis=0) - v.min(axis=0)).max())


def _json_row(args: list, cwd: Path) -> dict:
    return run_json(args, 3600, cwd, {**os.environ, "PYTHONPATH": str(cwd)})


def ours(name: str, times: int, level: int, extent: float, cwd: Path) -> dict:
    # Subdivided in the build's own process, float64 as trimesh makes it (the PLY the node reads holds float32,
    # as every Blender mesh does).
    row = _json_row([sys.executable, "-m", "benchmarks.core.run_one", str(SHARED / name), "surface", str(level),
                     repr(RELATIVE_ERROR * extent), "--no-error", f"--subdivide={times}"], cwd)
    return {"seconds": float(row["build_wall_seconds"]), "peak_build_mb": float(row["peak_build_mb"]),
            "leaves": int(row.get("leaves", 0)), "exact_queries": int(row.get("exact_queries", 0))}


def node(path: Path, voxels: int) -> dict:
    row = _json_row([sys.executable, "benchmarks/peers/blender_sdf_grid.py", str(path), "--voxels", str(voxels),
                     "--band", "3", "--repeats", "3"], Path(ROOT))
    return {"seconds": float(row["seconds_sdf_only"])}


def _worktree(rev: str, folder: Path) -> Path:
    tree = folder / "baseline"
    subprocess.run(["git", "worktree", "add", "--detach", str(tree), rev], cwd=ROOT, check=True,
                   capture_output=True, text=True)
    # This revision's runner (it knows --subdivide) over that revision's add-on: only the builder differs.
    shutil.copy(Path(ROOT) / "benchmarks" / "core" / "run_one.py", tree / "benchmarks" / "core" / "run_one.py")
    return tree


def run(name: str, times: int, level: int, rounds: int, baseline: str | None) -> dict:
    with tempfile.TemporaryDirectory(prefix="adf-large-") as tmp:
        folder = Path(tmp)
        path, faces, extent = subdivided(name, times, folder)
        tree = _worktree(baseline, folder) if baseline else None
        try:
            who = ["ours", "node"] + (["baseline"] if tree else [])
            runs = {w: [] for w in who}
            for r in range(rounds):
                for w in (who if r % 2 == 0 else who[::-1]):
                    if w == "node":
                        runs[w].append(node(path, 1 << level))
                    else:
                        runs[w].append(ours(name, times, level, extent, Path(ROOT) if w == "ours" else tree))
        finally:
            if tree is not None:
                subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, capture_output=True)
    med = {w: {k: float(np.median([x[k] for x in v])) for k in v[0]} for w, v in runs.items()}
    doc = {"mesh": name, "subdivisions": times, "faces": faces, "level": level, "rounds": rounds,
           "baseline": baseline, "runs": runs, "medians": med,
           "ratio": med["ours"]["seconds"] / med["node"]["seconds"], "bar": BAR}
    if "baseline" in med:
        doc["baseline_ratio"] = med["baseline"]["seconds"] / med["node"]["seconds"]
    return doc


def report(doc: dict) -> str:
    med = doc["medians"]
    lines = [
        f"# A large input: {doc['mesh']} subdivided {doc['subdivisions']}×, beside *Mesh to SDF Grid*",
        "",
        f"Generated by `python -m benchmarks.large_input` (git {doc['git']}, {doc['machine'].get('cpus', '?')} cores, "
        f"{doc['rounds']} interleaved rounds, medians). {doc['mesh']} subdivided {doc['subdivisions']}× "
        f"({doc['faces']:,} triangles), a level-{doc['level']} surface ADF at the core benchmark's threshold: the "
        "build's wall time in a fresh process (trees built before) and its peak RSS above the process with the "
        f"mesh and trees loaded; the node's *SDF only* time at the same voxel size ({1 << doc['level']} voxels "
        "across the padded box, band 3, best of 3).",
        "",
        "| build | seconds | peak MB above the trees | leaves | exact queries | over the node |",
        "|---|---|---|---|---|---|",
    ]
    for w, label in (("ours", "ours (this revision)"), ("baseline", f"ours at {doc.get('baseline')}")):
        if w in med:
            m = med[w]
            lines.append(f"| {label} | {m['seconds']:.2f} | {m['peak_build_mb']:.0f} | {m['leaves']:,.0f} | "
                         f"{m['exact_queries']:,.0f} | {m['seconds'] / med['node']['seconds']:.2f}× |")
    lines.append(f"| Mesh to SDF Grid (SDF only) | {med['node']['seconds']:.2f} | | | | 1.00× |")
    met = "met" if doc["ratio"] <= doc["bar"] else "**not met**"
    lines += ["", f"Figure (issue 24): ours over the node **{doc['ratio']:.2f}×**; the bar is ≤ {doc['bar']}× — {met}."]
    if "baseline" in med:
        lines.append(f"Peak memory above the trees: {med['ours']['peak_build_mb']:.0f} MB against "
                     f"{med['baseline']['peak_build_mb']:.0f} MB at {doc['baseline']}.")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m benchmarks.large_input", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="Suzanne subdivided once at level 5, one round (the tests)")
    ap.add_argument("--rounds", type=int, default=2, help="interleaved rounds (default 2)")
    ap.add_argument("--baseline", default=None, help="also build with the project at this git revision")
    ap.add_argument("--out", default=str(Path(ROOT) / "docs" / "benchmarks"), help="folder for the .json/.md")
    args = ap.parse_args(argv)
    if args.quick:
        doc = run("suzanne.obj", 1, 5, 1, None)
    else:
        doc = run("stanford-bunny.obj", 2, 9, args.rounds, args.baseline)
    doc = {**provenance(), **doc}
    write_report(args.out, "large-input-quick" if args.quick else "large-input", doc, report(doc))


if __name__ == "__main__":
    main()
