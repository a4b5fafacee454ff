"""Check ``adf_addon.planning.tradeoff_model`` against the sweep's measurements.

For every mesh of a trade-off JSON: run the model's probe once, predict the
leaves and the band max error of every measured boundary / surface row, and
ask :func:`suggest` for each target of the report. The result goes into the
JSON's ``model`` entry (the report's "Model check" section):

    python -m benchmarks.tradeoff.modelcheck docs/benchmarks/tradeoff.json

(``python -m benchmarks.tradeoff`` runs it at the end of a sweep.)
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from . import analysis as ta


def check_mesh(spec: str, rows: list[dict]) -> dict:
    """Probe one mesh, predict its rows and suggest settings for the report's targets."""
    from adf_addon.cli.commands import load_mesh
    from adf_addon.core import SignedDistance
    from adf_addon.planning import tradeoff_model as tm

    mesh = load_mesh(spec)
    distance = SignedDistance(mesh)
    lo, hi = mesh.bounds
    extent = float((hi - lo).max())
    t0 = time.perf_counter()
    probe = tm.probe(mesh, distance)
    probe_seconds = time.perf_counter() - t0
    checks = []
    for r in ta.measured(rows):
        if r["kind"] not in tm.KINDS:
            continue
        p = tm.predict(probe, r["kind"], r["max_level"], r["error_param"])
        checks.append({
            "kind": r["kind"], "max_level": r["max_level"], "relative_error": r["relative_error"],
            "leaves": r["leaves"], "predicted_leaves": p["leaves"],
            "bytes_resident": r["bytes_resident"], "predicted_bytes": p["resident_bytes"],
            "band_max": r["error"]["band"]["max"], "predicted_error": p["error"],
        })
    suggestions = {}
    for label, target in ta.TARGETS.items():
        s = tm.suggest(mesh, target * extent, probe_result=probe)
        s.pop("alternatives", None)
        suggestions[label] = s
    return {"probe_seconds": probe_seconds, "slope": probe.slope, "growth": probe.growth,
            "open_edges": probe.open_edges,
            "surface_extra": probe.surface_extra, "probe_band_max": probe.band_max,
            "rows": checks, "suggestions": suggestions}


def run(data: dict, paths: dict[str, str]) -> dict:
    """``{mesh: check_mesh(...)}`` for every mesh of ``data`` with a path in ``paths``."""
    out = {}
    for name in ta.names(data):
        if name in paths:
            out[name] = check_mesh(paths[name], ta.of(data["rows"], name=name))
            print(f"{name:9s} model checked ({out[name]['probe_seconds']:.1f}s probe)", file=sys.stderr)
    return out


def main(argv: list[str]) -> None:
    import tempfile

    from .shapes import mesh_paths

    path = Path(argv[0])
    data = json.loads(path.read_text())
    paths = mesh_paths(ta.names(data), Path(tempfile.mkdtemp(prefix="adf-tradeoff-")))
    data["model"] = run(data, paths)
    from .jsonfile import dump

    path.write_text(dump(data))


if __name__ == "__main__":
    main(sys.argv[1:])
