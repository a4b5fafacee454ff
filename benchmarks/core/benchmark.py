"""Core benchmark: build time and memory of ADFs vs a dense grid and Blender's Mesh to SDF Grid.

Writes ``docs/benchmarks/core.json`` (rows, machine, versions, git revision)
and ``docs/benchmarks/core.md``. Every build runs in a fresh process so peak
memory is measured per build; all runs happen in one invocation so ratios are
measured under the same conditions.

    .venv/bin/python -m benchmarks.core               # full sweep (by hand)
    .venv/bin/python -m benchmarks.core --quick       # small subset (CI)
    .venv/bin/python -m benchmarks.core --speed-only  # rerun only the speed section (:mod:`.speed`)
                                                      # into the committed JSON, and rewrite the report
    .venv/bin/python -m benchmarks.core --report-only # rewrite the report from the committed JSON

    # before/after in one run: another revision's builds alternate with ours in the speed section
    git archive main | tar -x -C /tmp/main-tree
    .venv/bin/python -m benchmarks.core --speed-only --baseline /tmp/main-tree --baseline-label main@REV
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..common import provenance
from ..common.json_run import run_json
from . import speed
from .inputs import ROOT, mesh_extent

SHARED = ROOT.parent / "shared" / "meshes"
OUT = ROOT / "docs" / "benchmarks"
KINDS = ("boundary", "surface", "global")
#: Error threshold relative to the mesh's largest extent: 1e-4 on the 0.155-wide bunny.
RELATIVE_ERROR = 1e-4 / 0.155
#: Global ADFs refine the whole volume; past this level they take minutes and GiBs.
GLOBAL_MAX_LEVEL = 8


def _python() -> str:
    return sys.executable


def _analytic_obj(tmp: Path) -> str:
    """A 102,400-triangle torus written to a temporary .obj (Blender reads files)."""
    import trimesh

    tm = trimesh.creation.torus(1.0, 0.35, major_sections=320, minor_sections=160)
    path = tmp / "torus-102k.obj"
    tm.export(path)
    return str(path)


def _blender_peer(mesh_path: str, voxels: int, repeats: int) -> dict:
    args = [_python(), "benchmarks/peers/blender_sdf_grid.py", mesh_path, "--voxels", str(voxels), "--band", "3"]
    return run_json(args + ["--repeats", str(repeats)], timeout=1200)


def _versions() -> dict:
    return provenance.versions(("numpy", "libigl", "trimesh", "bpy"))


def _git_revision() -> str:
    return provenance.git_revision()


def sweep(quick: bool, baseline=None) -> dict:
    levels = [5, 6] if quick else list(range(5, 11))
    tmp = Path(tempfile.mkdtemp(prefix="adf-bench-"))
    meshes = {"bunny": str(SHARED / "stanford-bunny.obj")}
    if not quick:
        meshes["torus-102k"] = _analytic_obj(tmp)
    rows, peers = [], []
    for name, path in meshes.items():
        extent, faces = mesh_extent(path)
        error = RELATIVE_ERROR * extent
        for kind in KINDS:
            for level in levels:
                if kind == "global" and level > GLOBAL_MAX_LEVEL:
                    continue
                row = run_json([_python(), "-m", "benchmarks.core.run_one", path, kind, str(level), repr(error)], 3600)
                row.update(name=name, error_param=error)
                rows.append(row)
                print(f"{name:11s} {kind:8s} L{level:<2d} {row['build_wall_seconds']:7.2f}s "
                      f"{row['leaves']:9d} leaves {100 * row['fraction_of_dense']:6.2f}% dense", file=sys.stderr)
        voxels_list = [64] if quick else [256]
        for voxels in voxels_list:
            peer = _blender_peer(path, voxels, repeats=1 if quick else 3)
            peer.update(name=name, voxels=voxels, faces=faces)
            peers.append(peer)
            print(f"{name:11s} Mesh to SDF Grid {voxels}: {peer['seconds']:.2f}s area ratio {peer['area_ratio']:.4g}",
                  file=sys.stderr)
    speed_entries = speed.run(SHARED, run_json, _python(), _blender_peer, quick, baseline=baseline)
    return {
        "generated": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "speed": speed_entries,
        "speed_generated": {"time": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "git": _git_revision(), "load": _load(),
                            "baseline": baseline[1] if baseline else None},
        "quick": quick,
        "load": _load(),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "processor": platform.processor()},
        "versions": _versions(),
        "git": _git_revision(),
        "relative_error": RELATIVE_ERROR,
        "rows": rows,
        "blender_mesh_to_sdf_grid": peers,
    }


def _tree_label(path: Path) -> str:
    """A source tree's git revision, or its path where it is no checkout (an exported tree)."""
    proc = subprocess.run(["git", "-C", str(path), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    return proc.stdout.strip() if proc.returncode == 0 and (path / ".git").exists() else str(path)


def _load() -> str:
    """The machine's load averages (1, 5, 15 min) when a timing was taken."""
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def _find(rows, name, kind, level):
    return next((r for r in rows if r["name"] == name and r["kind"] == kind and r["max_level"] == level), None)


def report(data: dict) -> str:
    rows, peers = data["rows"], data["blender_mesh_to_sdf_grid"]
    lines = [
        "# Core benchmark: build cost of ADFs",
        "",
        f"Generated {data['generated']} by `python -m benchmarks.core{' --quick' if data['quick'] else ''}`"
        f" at git `{data['git']}` on {data['machine']['platform']} ({data['machine']['cpus']} CPUs"
        + (f"; load averages at the end {data['load']}" if data.get("load") else "")
        + ");"
        f" versions {', '.join(f'{k} {v}' for k, v in data['versions'].items())}.",
        "",
        f"Error threshold: {data['relative_error']:.3g} × the mesh's largest extent (1e-4 on the bunny)."
        " Each build runs in a fresh process; *peak MB* is its peak RSS above the RSS after loading the mesh and"
        " the distance trees. *% dense* is `bytes_total` (what a saved ADF holds) over a dense float32 grid of the"
        " same finest resolution ((2^L+1)^3 × 4 bytes). Errors are measured at 50k fresh random points.",
        "",
        "| mesh | kind | level | build s | distance s | peak MB | cells | leaves | samples | bytes_total |"
        " % dense | max err (box) | rms err (box) | max err (band) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        e = r["error"]
        lines.append(
            f"| {r['name']} | {r['kind']} | {r['max_level']} | {r['build_wall_seconds']:.2f} |"
            f" {r['seconds']['distance_queries']:.2f} | {r['peak_build_mb']:.0f} | {r['cells']} | {r['leaves']} |"
            f" {r['samples']} | {r['bytes_total']} | {100 * r['fraction_of_dense']:.2f} | {e['box']['max']:.3g} |"
            f" {e['box']['rms']:.3g} | {e['band']['max']:.3g} |"
        )
    lines += ["", "## Surface vs boundary cells (the seed claims about +25%)", "",
              "| mesh | level | boundary cells | surface cells | ratio |", "|---|---|---|---|---|"]
    for name in dict.fromkeys(r["name"] for r in rows):
        for level in sorted({r["max_level"] for r in rows}):
            b, s = _find(rows, name, "boundary", level), _find(rows, name, "surface", level)
            if b and s:
                lines.append(f"| {name} | {level} | {b['cells']} | {s['cells']} | {s['cells'] / b['cells']:.2f} |")
    lines += ["", "## Blender's *Mesh to SDF Grid* (OpenVDB; version in the header), band 3 voxels, "
              "same finest voxel size", "",
              "| mesh | voxels across | seconds (best of runs) | SDF only s | active voxels | narrow-band bytes |"
              " output area / input area | Hausdorff |", "|---|---|---|---|---|---|---|---|"]
    for p in peers:
        voxels = p.get("active_voxels")
        band_bytes = f"{4 * voxels}" if voxels else "n/a"
        lines.append(
            f"| {p['name']} | {p['voxels']} | {p['seconds']:.2f} | {p.get('seconds_sdf_only') or float('nan'):.2f} |"
            f" {voxels or 'n/a'} | {band_bytes} | {p['area_ratio']:.4g} | {p['hausdorff']:.3g} |"
        )
    if data.get("speed"):
        sg = data.get("speed_generated") or {}
        lines += ["", *speed.report(data["speed"])]
        when, rev = sg.get("time", data["generated"]), sg.get("git", data["git"])
        before = f" before the run {sg['load_before']}, after it" if sg.get("load_before") else ""
        lines += ["", f"Speed section measured {when} at git `{rev}`"
                  + (f" against *before* = {sg['baseline']}" if sg.get("baseline") else "")
                  + f", load averages{before} {sg.get('load', 'n/a')} (1, 5, 15 min) on this shared 2-core machine."]
    bunny8 = _find(rows, "bunny", "surface", 8)
    peer = next((p for p in peers if p["name"] == "bunny" and p["voxels"] == 256), None)
    if bunny8 and peer:
        ratio = bunny8["build_wall_seconds"] / peer["seconds"]
        lines += [
            "",
            "## Bars of the core issue (measured in this run)",
            "",
            f"- Level-8 surface ADF of the bunny: {bunny8['build_wall_seconds']:.2f} s vs Mesh to SDF Grid at 256"
            f" voxels {peer['seconds']:.2f} s: **{ratio:.2f}×** (bar: ≤ 1.5×) — "
            + ("met." if ratio <= 1.5 else "**not met**; see the notes below."),
            f"- Its stored arrays: {bunny8['bytes_total']} bytes = **{100 * bunny8['fraction_of_dense']:.2f}%** of the"
            f" dense grid (bar: ≤ 5%) — " + ("met." if bunny8["fraction_of_dense"] <= 0.05 else "**not met**."),
            f"- What each reproduces: our ADF's zero level is a closed surface everywhere (the winding number fills"
            f" the scan's holes); Mesh to SDF Grid's meshed zero level has {100 * peer['area_ratio']:.3g}% of the"
            f" input area (Hausdorff {peer['hausdorff']:.3g}).",
            "",
            "## Notes",
            "",
            f"- Where the build time goes (sweep row): {bunny8['exact_queries']} exact signed-distance queries"
            f" ({bunny8['seconds']['distance_queries']:.2f} s in libigl:"
            f" {(bunny8['seconds'].get('distance_unsigned') or 0):.2f} s AABB for |d| on both cores,"
            f" {(bunny8['seconds'].get('distance_winding') or 0):.2f} s winding numbers for the"
            f" {bunny8['exact_queries'] - (bunny8.get('sign_inherited') or 0)} signs not inherited),"
            f" {(bunny8['seconds'].get('sign_inheritance') or 0):.2f} s deciding which signs are certain and"
            f" {bunny8['seconds']['subdivision']:.2f} s of vectorised subdivision logic."
            f" The ADF stores {bunny8['samples']} samples; the rest of the queries are the Frisken test points of"
            " cells that then stayed leaves, which the subdivision test needs (their exact values decide it, so"
            " no query can be skipped without changing the ADF).",
            "- Mesh to SDF Grid rasterises triangles into a 3-voxel band and never computes a global inside/outside:"
            " it does less work and, on an open scan, gets the sign wrong almost everywhere. Each exact query here"
            " pays for a BVH descent (libigl's AABB, |d|); most signs are inherited from a neighbour"
            " (`docs/sign-inheritance.md`), the rest pay for a Barnes-Hut winding number.",
            "- Timings on this 2-core machine vary by up to 2x with background load; both sides of each ratio are"
            " measured in the same run.",
        ]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small subset (levels 5-6, bunny, 64 voxels)")
    ap.add_argument("--out", type=Path, default=OUT, help="output folder")
    ap.add_argument("--speed-only", action="store_true", help="rerun the speed section into the committed JSON")
    ap.add_argument("--report-only", action="store_true", help="rewrite the report from the committed JSON")
    ap.add_argument("--baseline", type=Path, default=None,
                    help="speed section: a source tree of another revision (e.g. `git archive main | tar -x -C DIR`)"
                         " whose builds alternate with ours round by round, reported as *before*")
    ap.add_argument("--baseline-label", default=None, help="what --baseline is (default: its git revision or path)")
    args = ap.parse_args()
    baseline = None
    if args.baseline is not None:
        if not (args.baseline / "benchmarks" / "core" / "run_one.py").is_file():
            ap.error(f"--baseline {args.baseline}: no benchmarks/core/run_one.py there (a source tree of the project?)")
        baseline = (args.baseline.resolve(), args.baseline_label or _tree_label(args.baseline))
    if args.report_only:
        data = json.loads((args.out / "core.json").read_text())
        (args.out / "core.md").write_text(report(data))
        print(f"wrote {args.out / 'core'}.md (from the JSON)", file=sys.stderr)
        return
    if args.speed_only:
        path = args.out / "core.json"
        data = json.loads(path.read_text())
        load_before = _load()
        data["speed"] = speed.run(SHARED, run_json, _python(), _blender_peer, quick=False, baseline=baseline)
        data["speed_generated"] = {
            "time": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "git": _git_revision(), "load": _load(),
            "load_before": load_before, "baseline": baseline[1] if baseline else None,
        }
        path.write_text(json.dumps(data, indent=1))
        (args.out / "core.md").write_text(report(data))
        print(f"wrote {args.out / 'core'}.md (speed section)", file=sys.stderr)
        return
    data = sweep(args.quick, baseline)
    args.out.mkdir(parents=True, exist_ok=True)
    stem = "core-quick" if args.quick else "core"
    (args.out / f"{stem}.json").write_text(json.dumps(data, indent=1))
    (args.out / f"{stem}.md").write_text(report(data))
    print(f"wrote {args.out / stem}.md", file=sys.stderr)


if __name__ == "__main__":
    main()
