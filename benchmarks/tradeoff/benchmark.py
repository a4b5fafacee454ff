"""Speed/accuracy trade-off of ADFs, with a dense grid and Blender's Mesh to SDF Grid side by side.

Sweeps meshes x kind x max level x error threshold (``benchmarks.tradeoff.sweep``
says what is run and what is skipped, and why), one fresh process per
measurement (``benchmarks.tradeoff.run_one``), and writes to ``--out``:

* ``tradeoff.json`` — every row (machine, versions, git revision, the plan,
  ADF rows, dense-grid rows, Blender rows, skipped configurations);
* ``tradeoff.md`` — the report (``benchmarks.tradeoff.report``);
* ``tradeoff-*.png`` — error vs memory / build time / frame time per mesh,
  one curve per kind, Pareto front marked (``benchmarks.tradeoff.plots``);
* in the JSON's ``model`` entry, ``adf_addon.planning.tradeoff_model`` checked
  against the measured rows (``benchmarks.tradeoff.modelcheck``).

    .venv/bin/python -m benchmarks.tradeoff             # full sweep, by hand (~35 min here)
    .venv/bin/python -m benchmarks.tradeoff --quick     # small subset, CI (< 3 min)
    .venv/bin/python -m benchmarks.tradeoff --report-only   # re-render md/png from the json
    .venv/bin/python -m benchmarks.tradeoff --model-only    # re-check the model, then re-render

Quick mode writes ``tradeoff-quick.*`` instead.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from dataclasses import asdict
from pathlib import Path

from ..common import provenance
from . import modelcheck as tradeoff_modelcheck
from .jsonfile import dump
from .shapes import mesh_paths
from .sweep import FULL, QUICK, Plan, Sweep

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "docs" / "benchmarks"


def _extent(path: str) -> float:
    from adf_addon.cli.commands import load_mesh

    lo, hi = load_mesh(path).bounds
    return float((hi - lo).max())


def _document(plan: Plan, quick: bool, sweep: Sweep | None, complete: bool) -> dict:
    gl = next((r["render"]["gl"] for r in (sweep.rows if sweep else []) if "render" in r), None)
    return {
        "generated": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "command": "python -m benchmarks.tradeoff" + (" --quick" if quick else ""),
        "quick": quick,
        "complete": complete,
        "machine": {**provenance.machine(), "load_average_at_end": list(os.getloadavg()), "gl": gl},
        "versions": provenance.versions((*provenance.PACKAGES, "matplotlib")),
        "git": provenance.git_revision(),
        "plan": asdict(plan),
        "wall_seconds": time.perf_counter() - sweep.start if sweep else 0.0,
        "rows": sweep.rows if sweep else [],
        "dense": sweep.dense if sweep else [],
        "blender": sweep.blender if sweep else [],
        "field_peers": sweep.field_peers if sweep else [],
        "skipped": sweep.skipped if sweep else [],
    }


def sweep(plan: Plan, quick: bool, json_path: Path) -> dict:
    """Run the plan; the JSON is rewritten after every mesh so a crash keeps what was measured."""
    tmp = Path(tempfile.mkdtemp(prefix="adf-tradeoff-"))
    paths = mesh_paths(plan.meshes, tmp)
    s = Sweep(plan, paths)
    for name in plan.meshes:
        s.run_adfs(name, _extent(paths[name]))
        s.run_dense(name)
        s.run_blender(name)
        json_path.write_text(dump(_document(plan, quick, s, complete=False)))
    data = _document(plan, quick, s, complete=True)
    data["model"] = tradeoff_modelcheck.run(data, paths)
    json_path.write_text(dump(data))
    return data


def write_outputs(data: dict, out: Path, stem: str) -> list[Path]:
    """The markdown report and its plots for ``data``; returns the paths written."""
    from .plots import write_plots
    from .report import report

    plots = write_plots(data, out, stem)
    md = out / f"{stem}.md"
    md.write_text(report(data, {k: p.name for k, p in plots.items()}))
    return [md, *plots.values()]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small subset for CI (2 meshes, levels 5-6)")
    ap.add_argument("--out", type=Path, default=OUT, help="output folder (default docs/benchmarks)")
    ap.add_argument("--report-only", action="store_true", help="regenerate the report and plots from the JSON")
    ap.add_argument("--model-only", action="store_true",
                    help="rerun the model check on the JSON's rows (after changing the model), then the report")
    args = ap.parse_args(argv)
    stem = "tradeoff-quick" if args.quick else "tradeoff"
    args.out.mkdir(parents=True, exist_ok=True)
    json_path = args.out / f"{stem}.json"
    if args.report_only or args.model_only:
        data = json.loads(json_path.read_text())
        if args.model_only:
            paths = mesh_paths(data["plan"]["meshes"], Path(tempfile.mkdtemp(prefix="adf-tradeoff-")))
            data["model"] = tradeoff_modelcheck.run(data, paths)
            json_path.write_text(dump(data))
    else:
        data = sweep(QUICK if args.quick else FULL, args.quick, json_path)
    for path in write_outputs(data, args.out, stem):
        print(f"wrote {path}", file=sys.stderr)
    print(f"sweep wall time {data['wall_seconds'] / 60:.1f} min", file=sys.stderr)


if __name__ == "__main__":
    main()
