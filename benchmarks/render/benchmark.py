"""Render benchmark: iterations, probes and frame times of the sphere tracer, ADF layouts vs a dense grid.

Writes ``docs/benchmarks/render.json`` (rows, machine, versions, GL renderer,
git revision), ``docs/benchmarks/render.md`` and the pictures
``docs/benchmarks/render-<mesh>-<view>.png``. Every (mesh, level) runs in a
fresh process (``benchmarks.render.run_one``) that builds the three ADF kinds,
packs each in the ``hash`` (seed) and ``grid`` layouts, computes the
dense-grid peer and traces them all round-robin, so the ratios are measured
under the same load.

    .venv/bin/python -m benchmarks.render            # full sweep (by hand, 14-21 min on 2 shared cores)
    .venv/bin/python -m benchmarks.render --quick    # small subset (CI, well under a minute)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..common import provenance

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "meshes"
OUT = ROOT / "docs" / "benchmarks"
#: Error threshold relative to the mesh's largest extent, the core benchmark's (1e-4 on the 0.155-wide
#: bunny), so these are the ADFs of docs/benchmarks/core.md. A quarter of it would take the smooth torus
#: past level 7, but the bunny's global level-8 ADF to 5.8M leaves (140 s, 5 GB) per configuration.
RELATIVE_ERROR = 1e-4 / 0.155


def project_meshes() -> dict:
    """The rendering benchmarks' meshes, name -> path or ``demo:<shape>``: the four shared real meshes and
    the analytic torus (a fresh dict per call: a plan may change its own)."""
    return {
        "bunny": str(SHARED / "stanford-bunny.obj"),
        "spot": str(SHARED / "spot.obj"),
        "suzanne": str(SHARED / "suzanne.obj"),
        "teapot": str(SHARED / "teapot.obj"),
        "torus": "demo:torus",
    }


@dataclass
class Plan:
    """What one invocation measures."""

    meshes: dict = field(default_factory=project_meshes)
    levels: tuple = (6, 7, 8)
    pixels: int = 512
    views: tuple = ("front", "top", "iso")
    rounds: int = 7
    dense_cap_s: float = 200.0
    picture_meshes: tuple = ("bunny", "torus")
    picture_level: int = 8
    picture_pixels: int = 384
    #: Issue 15's figure: the bunny's surface ADF under the oblique camera (``measure.oblique_camera``).
    oblique_meshes: tuple = ("bunny",)
    oblique_level: int = 8
    oblique_pixels: int = 512


QUICK = Plan(meshes={"torus": "demo:torus"}, levels=(5,), pixels=128, views=("iso",), rounds=2, dense_cap_s=30.0,
             picture_meshes=("torus",), picture_level=5, picture_pixels=128, oblique_meshes=("torus",),
             oblique_level=5, oblique_pixels=128)


def _run_json(args: list[str], timeout: float) -> dict:
    proc = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed: {proc.stderr.strip().splitlines()[-3:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _extent(spec: str) -> float:
    from adf_addon.cli.commands import load_mesh

    lo, hi = load_mesh(spec).bounds
    return float((hi - lo).max())


def _versions() -> dict:
    return provenance.versions(("numpy", "libigl", "trimesh", "moderngl"))


def _git_revision() -> str:
    return provenance.git_revision()


def _load_average() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def sweep(plan: Plan, picture_dir: Path) -> dict:
    rows = []
    t0 = time.perf_counter()
    for name, spec in plan.meshes.items():
        error = RELATIVE_ERROR * _extent(spec)
        for level in plan.levels:
            args = [sys.executable, "-m", "benchmarks.render.run_one", spec, name, str(level), repr(error),
                    "--pixels", str(plan.pixels), "--views", ",".join(plan.views), "--rounds", str(plan.rounds),
                    "--dense-cap-s", str(plan.dense_cap_s)]
            if name in plan.picture_meshes and level == plan.picture_level:
                args += ["--pictures", str(picture_dir), "--picture-pixels", str(plan.picture_pixels)]
            if name in plan.oblique_meshes and level == plan.oblique_level:
                args += ["--oblique", "--oblique-pixels", str(plan.oblique_pixels)]
            load_before = _load_average()
            row = _run_json(args, timeout=3600)
            row["load_average_before"] = load_before
            rows.append(row)
            ms = {k: 1000 * v["frame_seconds"] for k, v in row["fields"].items() if k in ("surface/hash",
                                                                                        "surface/grid", "dense")}
            print(f"{name:8s} L{level} {row['wall_seconds']:6.1f}s  frame ms "
                  + "  ".join(f"{k} {v:.1f}" for k, v in ms.items()), file=sys.stderr)
    gl = next((r["gl"] for r in rows if r.get("gl")), {})
    renderer = (gl.get("renderer") or "").lower()
    software = any(s in renderer for s in ("llvmpipe", "softpipe", "swrast", "lavapipe"))
    return {
        "generated": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "quick": plan is QUICK,
        "plan": {k: v for k, v in plan.__dict__.items()},
        "relative_error": RELATIVE_ERROR,
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "processor": platform.processor()},
        "versions": _versions(),
        "git": _git_revision(),
        "gl": gl,
        "real_gpu": None if software else gl.get("renderer"),
        "real_gpu_note": "real GPU: not available in this run" if software else f"real GPU: {gl.get('renderer')}",
        "sweep_seconds": time.perf_counter() - t0,
        "rows": rows,
    }


def main() -> None:
    from . import report as render_report

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small subset (torus, level 5, 128 px, one view)")
    ap.add_argument("--out", type=Path, default=OUT, help="output folder")
    args = ap.parse_args()
    plan = QUICK if args.quick else Plan()
    args.out.mkdir(parents=True, exist_ok=True)
    # Quick pictures go to their own folder so a quick run never overwrites the report's pictures.
    picture_dir = args.out / "render-quick-pictures" if args.quick else args.out
    picture_dir.mkdir(parents=True, exist_ok=True)
    data = sweep(plan, picture_dir)
    data["picture_dir"] = os.path.relpath(picture_dir, args.out)
    stem = "render-quick" if args.quick else "render"
    (args.out / f"{stem}.json").write_text(json.dumps(data, indent=1))
    (args.out / f"{stem}.md").write_text(render_report.report(data))
    print(f"wrote {args.out / stem}.md in {data['sweep_seconds']:.0f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
