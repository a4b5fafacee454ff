"""Is ``--error E`` a promise? Measured max |ADF - exact| / E at fresh random points, old test vs new.

    python -m benchmarks.threshold [--quick] [--out DIR]

For the sphere, the torus and the Stanford bunny at max levels 5-7 (global
ADFs, E = 1/16 of the finest cell, plus the issue's case: the sphere at
level 7 with E = 1e-3) and at level 7 for surface and boundary ADFs (the band
within two finest cells of the surface), build twice: with the old split test
(estimate > E, ``MARGIN = 1``; boundary/surface cells split only for a
crossing child) and with the new one (``adf_addon.core.threshold.MARGIN``,
crossing cells above it split; one level above the max level, a cell between
the margin and E splits only when its second look, 8 more points, says so:
``DENSE_MARGIN``), and measure at 20,000 fresh random
points never used by the build (a different seed per row):

* ``max/E all``: over every point (global) or every band point;
* ``max/E promised``: over the points in leaves where the build promises the
  threshold, i.e. excluding the max-level leaves it reports as unmet
  (``info["threshold_unmet"]``, predicted from the ADF's own samples);
* the unmet leaves' share of the cube, the cells and the build seconds of both.

Writes ``threshold.json`` (and ``threshold-quick.json``) into ``--out``
(default ``docs/benchmarks``); ``benchmarks/tradeoff/report.py`` renders it as
the section "The threshold as a promise" of ``docs/benchmarks/tradeoff.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from unittest import mock

import numpy as np

from adf_addon.core import threshold as threshold_rule
from adf_addon.core.build import build
from adf_addon.core.distance import SignedDistance
from adf_addon.core.mesh import Mesh
from adf_addon.core.params import BuildParams
from adf_addon.core.sampling import locate, sample
from adf_addon.core.stats import band_points

from ..common.provenance import git_revision, machine, versions
from ..tradeoff.shapes import ROOT, SHARED, _generated

POINTS = 20_000
LEVELS = (5, 6, 7)
SHAPES = ("sphere", "torus", "bunny")


def load(name: str) -> Mesh:
    if name == "bunny":
        return Mesh.from_file(SHARED / "stanford-bunny.obj")
    tm = _generated(name)
    return Mesh.from_arrays(tm.vertices, tm.faces)


def measure(adf, distance, seed: int, points: int) -> dict:
    """Max |ADF - exact| / E over fresh points: all of them and those in promised leaves."""
    rng = np.random.default_rng(seed)
    E = adf.info["threshold"]
    if adf.kind == "global":
        p = adf.origin + rng.random((points, 3)) * adf.size
        exact = distance.signed(p)
    else:
        width = 2.0 * adf.finest_cell
        p = band_points(distance, width, points, rng)
        p = p[np.all((p >= adf.origin) & (p <= adf.origin + adf.size), axis=1)]
        exact = distance.signed(p)
        keep = np.abs(exact) <= width
        p, exact = p[keep], exact[keep]
    err = np.abs(sample(adf, p) - exact)
    leaf, _, _ = locate(adf, p)
    promised = threshold_rule.promised_leaves(adf)[leaf]
    return {
        "points": int(len(p)),
        "max_over_E_all": float(err.max() / E),
        "max_over_E_promised": float(err[promised].max() / E) if promised.any() else None,
        "promised_points": int(promised.sum()),
    }


def run_one(mesh, distance, kind, level, E, margin, seed, points) -> dict:
    old = margin == 1.0
    with mock.patch.object(threshold_rule, "MARGIN", margin), \
            mock.patch.object(threshold_rule, "PROMISE_NEAR_SURFACE", not old):
        t0 = time.perf_counter()
        adf = build(mesh, BuildParams(kind=kind, max_level=level, error=E, thickness=0), distance=distance)
        seconds = time.perf_counter() - t0
        row = {"kind": kind, "level": level, "E": E, "margin": margin, "cells": int(len(adf.leaf_level)),
               "samples": int(len(adf.sample_value)), "build_seconds": seconds,
               "unmet_volume_fraction": adf.info["threshold_unmet"]["volume_fraction"],
               "unmet_leaves": adf.info["threshold_unmet"]["leaves"]}
        row.update(measure(adf, distance, seed, points))
    return row


def configurations(quick: bool):
    if quick:
        return [("sphere", "global", 4, None), ("sphere", "surface", 5, None)]
    out = [("sphere", "global", 7, 1e-3)]
    out += [(s, "global", lv, None) for s in SHAPES for lv in LEVELS]
    out += [(s, k, 7, None) for s in SHAPES for k in ("boundary", "surface")]
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.threshold", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two small configurations (the test suite runs this)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks"), help="folder for threshold[-quick].json")
    ap.add_argument("--points", type=int, default=POINTS, help="fresh points per row (default 20,000)")
    args = ap.parse_args(argv)
    meshes, rows = {}, []
    for seed, (name, kind, level, E) in enumerate(configurations(args.quick), start=1000):
        if name not in meshes:
            mesh = load(name)
            meshes[name] = (mesh, SignedDistance(mesh))
        mesh, distance = meshes[name]
        from adf_addon.core.build import cubic_domain

        _, size = cubic_domain(mesh, BuildParams().padding)
        E = E if E is not None else size / (1 << level) / 16.0
        pair = {}
        for label, margin in (("old", 1.0), ("new", threshold_rule.MARGIN)):
            pair[label] = run_one(mesh, distance, kind, level, E, margin, seed, args.points)
        rows.append({"mesh": name, "kind": kind, "level": level, "E": E, **pair})
        print(json.dumps(rows[-1]), flush=True)
    doc = {"rows": rows, "points": args.points, "margin": threshold_rule.MARGIN,
           "dense_margin": threshold_rule.DENSE_MARGIN, "dense_levels": threshold_rule.DENSE_LEVELS,
           "kink_decay": threshold_rule.KINK_DECAY, "machine": machine(), "versions": versions(),
           "git": git_revision(), "load_average": os.getloadavg()}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / ("threshold-quick.json" if args.quick else "threshold.json")).write_text(json.dumps(doc, indent=1))


if __name__ == "__main__":
    main()
