"""GPU run of the render benchmark: frame times at 1920 x 1080 on a real GPU, llvmpipe's beside them.

A GPU may be lent for a few minutes only, so nothing is built there: the ADFs
are built once beforehand (``--prepare``, into ``--cache``, git-ignored) and
the run only loads, packs and traces them. Every (mesh, kind, level) is packed
in both layouts (``hash``, ``grid``); the surface ADF is also traced by the
sphere march the project used before issue 15 (``surface/grid/sphere``).
Frames are timed round-robin (``benchmarks.render.measure``) under the render
benchmark's views, framed for 16:9.

Each run writes ``gpu-<renderer>.json`` into ``--out``: ``gpu-llvmpipe.json``
on Mesa's software rasteriser (the reference, run on this machine and
committed), ``gpu-run.json`` on anything else; ``gpu.md`` is then written from
both, with the llvmpipe / GPU ratio wherever the two ran the same shaders on
the same ADFs (their fingerprints are compared, not just the git revision).

    .venv/bin/python -m benchmarks.gpu --prepare        # build the ADFs (minutes, here)
    .venv/bin/python -m benchmarks.gpu                  # trace them: llvmpipe here, or the GPU there
    .venv/bin/python -m benchmarks.gpu --report-only    # gpu.md from the JSON files
    .venv/bin/python -m benchmarks.gpu --quick --out DIR   # torus level 5 at 192 x 108, end to end (tests)

On a GPU machine (docs/benchmarks/gpu.md says how): carry the cache folder,
run ``python -m benchmarks.gpu``, keep ``docs/benchmarks/gpu-run.json`` and
``gpu.md``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..common import provenance
from ..render.benchmark import RELATIVE_ERROR, ROOT, project_meshes

OUT = ROOT / "docs" / "benchmarks"
CACHE = ROOT / "benchmarks" / "gpu" / "cache"
SOFTWARE = ("llvmpipe", "softpipe", "swrast", "lavapipe")
LAYOUTS = ("hash", "grid")
SPHERE = "surface/grid/sphere"


@dataclass
class Plan:
    """What one run measures (the same plan on both machines, so their rows pair up)."""

    meshes: dict = field(default_factory=project_meshes)
    kinds: tuple = ("surface", "boundary", "global")
    levels: tuple = (8,)
    width: int = 1920
    height: int = 1080
    views: tuple = ("front", "top", "iso")
    #: Timed rounds on a GPU (frames take milliseconds) and on llvmpipe (about a second each at 1080p).
    rounds_gpu: int = 15
    rounds_software: int = 1


QUICK = Plan(meshes={"torus": "demo:torus"}, kinds=("surface", "boundary"), levels=(5,), width=192, height=108,
             views=("iso",), rounds_gpu=3, rounds_software=1)


def software(renderer: str | None) -> bool:
    return any(s in (renderer or "").lower() for s in SOFTWARE)


def _cache_file(cache: Path, name: str, kind: str, level: int) -> Path:
    return cache / f"{name}-{kind}-{level}.npz"


def prepare(plan: Plan, cache: Path) -> list[Path]:
    """Build every ADF of ``plan`` that ``cache`` lacks (the render benchmark's error threshold)."""
    from adf_addon.cli.commands import load_mesh
    from adf_addon.core import BuildParams, SignedDistance, build, storage

    cache.mkdir(parents=True, exist_ok=True)
    files = []
    for name, spec in plan.meshes.items():
        mesh = None
        for level in plan.levels:
            for kind in plan.kinds:
                path = _cache_file(cache, name, kind, level)
                files.append(path)
                if path.is_file():
                    continue
                if mesh is None:
                    mesh = load_mesh(spec)
                    lo, hi = mesh.bounds
                    error, distance = RELATIVE_ERROR * float((hi - lo).max()), SignedDistance(mesh)
                t0 = time.perf_counter()
                adf = build(mesh, BuildParams(kind=kind, max_level=level, error=error), distance=distance)
                storage.save(adf, path)
                print(f"built {path.name}: {adf.leaf_count} leaves in {time.perf_counter() - t0:.1f} s",
                      file=sys.stderr)
    return files


def fingerprint(files) -> str:
    """sha256 (16 hex digits) of the shader sources and the ADF files: equal means the same work was timed."""
    h = hashlib.sha256()
    shaders = sorted((ROOT / "shaders").rglob("*.glsl")) + sorted((ROOT / "shaders").rglob("*.json"))
    for path in [*shaders, *sorted(files)]:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _nvidia_smi() -> dict | None:
    if shutil.which("nvidia-smi") is None:
        return None
    try:
        out = subprocess.run(["nvidia-smi", "--query-gpu=name,driver_version,memory.total", "--format=csv,noheader"],
                             capture_output=True, text=True, timeout=30).stdout.strip().splitlines()
    except (OSError, subprocess.SubprocessError):
        return None
    if not out:
        return None
    name, driver, memory = (x.strip() for x in (out[0].split(",") + ["", "", ""])[:3])
    return {"name": name, "driver": driver, "memory": memory}


def run(plan: Plan, cache: Path) -> dict:
    """Trace every prepared ADF; one document with the GL identity and a row per (mesh, level)."""
    from adf_addon.cli.commands import load_mesh
    from adf_addon.core import storage
    from adf_addon.gl.context import describe, get_context
    from adf_addon.gl.renderer import TraceRenderer
    from adf_addon.shading import camera as cam

    from ..render import measure as rm
    from ..render import tracers

    files = prepare(plan, cache)  # nothing to build when the cache was carried along
    gl = describe(get_context())
    rounds = plan.rounds_software if software(gl["renderer"]) else plan.rounds_gpu
    size = (plan.width, plan.height)
    t_start = time.perf_counter()
    rows = []
    for name, spec in plan.meshes.items():
        lo, hi = load_mesh(spec).bounds
        cams = {v: cam.frame_bounds(lo, hi, v, aspect=plan.width / plan.height) for v in plan.views}
        for level in plan.levels:
            renderers, row = {}, {"name": name, "max_level": level, "adfs": {}}
            try:
                for kind in plan.kinds:
                    adf = storage.load(_cache_file(cache, name, kind, level))
                    row["adfs"][kind] = {"leaves": adf.leaf_count, "level_reached": int(adf.leaf_level.max())}
                    for layout in LAYOUTS:
                        renderers[f"{kind}/{layout}"] = TraceRenderer(adf, layout=layout)
                    if kind == "surface":
                        renderers[SPHERE] = TraceRenderer(adf, pack=renderers["surface/grid"].pack,
                                                          search_path=tracers.search_path("sphere"))
                t0 = time.perf_counter()
                fields = rm.measure(renderers, cams, size, rounds)
                row["seconds"] = time.perf_counter() - t0
                row["fields"] = {label: {**entry, "gpu_bytes": int(renderers[label].pack.bytes["total"])}
                                 for label, entry in fields.items()}
            finally:
                for r in renderers.values():
                    r.release()
            rows.append(row)
            print(f"{name} L{level}: {row['seconds']:.1f} s", file=sys.stderr)
    return {
        "generated": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "plan": asdict(plan),
        "rounds": rounds,
        "gl": gl,
        "nvidia_smi": _nvidia_smi(),
        "software": software(gl["renderer"]),
        "git": provenance.git_revision(),
        "fingerprint": fingerprint(files),
        "machine": provenance.machine(),
        "versions": provenance.versions(("numpy", "moderngl")),
        "seconds": time.perf_counter() - t_start,
        "rows": rows,
    }


def main(argv=None) -> None:
    from . import report as gpu_report

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="torus level 5 at 192x108, end to end")
    ap.add_argument("--prepare", action="store_true", help="only build the ADFs into --cache")
    ap.add_argument("--report-only", action="store_true", help="only write gpu.md from the JSON files in --out")
    ap.add_argument("--cache", type=Path, default=None, help=f"ADF folder (default {os.path.relpath(CACHE, ROOT)})")
    ap.add_argument("--out", type=Path, default=OUT, help="folder of the JSON files and gpu.md")
    args = ap.parse_args(argv)
    plan = QUICK if args.quick else Plan()
    cache = args.cache or (args.out / "gpu-quick-cache" if args.quick else CACHE)
    stem = "gpu-quick" if args.quick else "gpu"
    args.out.mkdir(parents=True, exist_ok=True)
    if args.prepare:
        files = prepare(plan, cache)
        print(f"{len(files)} ADFs in {cache} ({sum(f.stat().st_size for f in files) / 2**20:.1f} MiB)",
              file=sys.stderr)
        return
    if not args.report_only:
        data = run(plan, cache)
        name = f"{stem}-llvmpipe.json" if data["software"] else f"{stem}-run.json"
        (args.out / name).write_text(json.dumps(data, indent=1))
        print(f"wrote {args.out / name}", file=sys.stderr)
    reference = _read(args.out / f"{stem}-llvmpipe.json")
    gpu = _read(args.out / f"{stem}-run.json")
    (args.out / f"{stem}.md").write_text(gpu_report.report(gpu, reference, quick=args.quick))
    print(f"wrote {args.out / stem}.md", file=sys.stderr)


def _read(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.is_file() else None


if __name__ == "__main__":
    main()
