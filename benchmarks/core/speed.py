"""Build speed against Blender's Mesh to SDF Grid, and where the time goes (issue 12's bars).

Level-8 surface ADFs of the bunny (``--error 1e-4``), Spot and Suzanne
(``--error`` 6.45e-4 x the largest extent) against the node at the same voxel
size (the ADF's finest cell: 1.1 x the extent / 256). Builds run in fresh
processes (:mod:`.run_one`), alternating this builder (sign inheritance) and
the reference engine (every sign from the winding number) round by round, so
both see the same background load; the node runs its own repeats. Each side
reports its best run (the node's figure is best-of too) and the median; the
ratios use the best runs.
"""

from __future__ import annotations

import statistics
import sys

#: (name, file in ../shared/meshes, error: absolute or relative to the largest extent)
MESHES = (
    ("bunny", "stanford-bunny.obj", ("absolute", 1e-4)),
    ("spot", "spot.obj", ("relative", 6.45e-4)),
    ("suzanne", "suzanne.obj", ("relative", 6.45e-4)),
)
#: The issue's bars: ratio of our build to the node in the same run.
BARS = {"bunny": 2.0, "spot": 2.5, "suzanne": 2.5}
GOAL_BUNNY = 1.0
PHASES = (
    "distance_unsigned", "distance_winding", "sign_inheritance", "sheets", "subdivision", "assemble", "threshold_check",
)
#: Engines in the order each round runs them: *before* (a baseline tree, when given), ours, the reference.
ENGINES = ("baseline", "inherit", "reference")
ENGINE_NAMES = {"inherit": "ours", "baseline": "before", "reference": "reference"}


def run(shared, run_json, python, peer, quick: bool, baseline=None) -> list[dict]:
    """One entry per mesh: our builds (both engines), the node, ratios and the phase breakdown.

    ``baseline``: optional ``(source tree, label)`` of another revision, whose
    builds (its own ``benchmarks.core.run_one``, sign inheritance on) join the
    round-robin as *before*, so before and after see the same background load.
    """
    from .inputs import ROOT, mesh_extent

    level = 6 if quick else 8
    rounds = 1 if quick else 5
    meshes = MESHES[:1] if quick else MESHES
    out = []
    for name, file, (how, value) in meshes:
        path = str(shared / file)
        extent, faces = mesh_extent(path)
        error = value if how == "absolute" else value * extent
        runs = {engine: [] for engine in ENGINES if engine != "baseline" or baseline is not None}
        for _ in range(rounds):
            for engine in runs:
                args = [python, "-m", "benchmarks.core.run_one", path, "surface", str(level), repr(error), "--no-error"]
                if engine == "reference":
                    args.append("--reference")
                cwd = baseline[0] if engine == "baseline" else ROOT
                runs[engine].append(run_json(args, 1800, cwd=cwd))
        node = peer(path, voxels=1 << level, repeats=1 if quick else 5)
        entry = {"name": name, "faces": faces, "level": level, "error": error, "node_seconds": node["seconds"]}
        if baseline is not None:
            entry["baseline_label"] = baseline[1]
        for engine, rows in runs.items():
            walls = [r["build_wall_seconds"] for r in rows]
            best = min(rows, key=lambda r: r["build_wall_seconds"])
            phases = {k: best["seconds"].get(k) for k in PHASES}
            entry[engine] = {
                "best": min(walls),
                "median": statistics.median(walls),
                "walls": walls,
                "ratio": min(walls) / node["seconds"],
                "phases": phases,
                # What no phase names (a revision without the newer phases counts them here).
                "other": best["build_wall_seconds"] - sum(v for v in phases.values() if v),
                "exact_queries": best["exact_queries"],
                "sign_inherited": best["sign_inherited"],
                "winding_queries": best["winding_queries"],
                "leaves": best["leaves"],
                "samples": best["samples"],
                "peak_build_mb": max(r.get("peak_build_mb", 0.0) for r in rows),
            }
        if baseline is not None:
            same = all(entry["baseline"][k] == entry["inherit"][k] for k in ("exact_queries", "leaves", "samples"))
            entry["baseline_same_octree"] = same
        print(
            f"speed {name:8s} L{level} ours {entry['inherit']['best']:.2f}s reference {entry['reference']['best']:.2f}s"
            + (f" before {entry['baseline']['best']:.2f}s" if baseline is not None else "")
            + f" node {node['seconds']:.2f}s -> {entry['inherit']['ratio']:.2f}x",
            file=sys.stderr,
        )
        out.append(entry)
    return out


def _engines(entry: dict) -> list[str]:
    return [e for e in ("inherit", "baseline", "reference") if e in entry]


#: Phases spent in libigl's trees (the queries themselves) and in our numpy code around them.
LIBIGL_PHASES = ("distance_unsigned", "distance_winding", "sheets")
NUMPY_PHASES = ("sign_inheritance", "subdivision", "assemble", "threshold_check")


def _split_seconds(run: dict) -> tuple[float, float]:
    """(libigl, numpy) seconds of a best run; *other* counts as numpy (Python between the phases)."""
    ph = run["phases"]
    libigl = sum(ph.get(k) or 0.0 for k in LIBIGL_PHASES)
    return libigl, sum(ph.get(k) or 0.0 for k in NUMPY_PHASES) + run.get("other", 0.0)


def _where_the_time_goes(entries: list[dict]) -> list[str]:
    """Markdown lines: libigl's share against the numpy around it, before and after (when measured)."""
    lines = [
        "Where the time goes: *libigl* is unsigned + winding + sheets (tree traversals, every one needed for a"
        " split decision or a stored sample), *numpy* the rest (inheritance,"
        " subdivision, assemble, threshold, other).",
        "",
    ]
    for e in entries:
        parts = []
        for engine in _engines(e):
            libigl, numpy_s = _split_seconds(e[engine])
            parts.append(f"{ENGINE_NAMES[engine]} {libigl:.2f} s libigl + {numpy_s:.2f} s numpy")
        lines.append(f"- {e['name']}: " + "; ".join(parts) + ".")
    if "baseline" in entries[0]:
        same = all(e.get("baseline_same_octree") for e in entries)
        counts = "; ".join(
            f"{e['name']} {e['baseline']['leaves']:,} → {e['inherit']['leaves']:,} leaves,"
            f" {e['baseline']['exact_queries']:,} → {e['inherit']['exact_queries']:,} exact queries"
            for e in entries if "leaves" in e["baseline"])
        lines += [
            "",
            f"*before* ({entries[0].get('baseline_label')}) → *ours*: {counts}."
            + (" The same octrees: only the code around the queries differs." if same else
               " The octrees differ: compare the phases and counts, not the samples (`git log` between the two"
               " revisions says what changed in the builder)."),
        ]
    return lines


def floors(entry: dict) -> dict:
    """What the best run of *ours* says about any engine: the build's ratio to the node with parts taken away.

    Figures from the measured phases (seconds of one run, so they share its load):

    * ``free_engine``: libigl's phases (|d|, winding numbers, sheets) cost nothing; the numpy
      bookkeeping stays (the octree logic, sign inheritance, assembly, the threshold check);
    * ``samples_only``: only the stored samples are queried (every query that only decides a split, the
      test points of cells that stay leaves and the second look's octant centres, costs nothing);
    * ``engine_speedup_needed``: how many times faster libigl's phases must get to meet the bar with the
      numpy as measured (``None``: the numpy alone is over the bar, so no engine suffices), and the same
      with the numpy halved (``..._numpy_halved``);
    * ``unsigned_speedup_needed_numpy_free``: how many times faster the |d| queries alone (the AABB, what a
      closest-point engine such as fcpw replaces; it has no winding number) must get with the numpy free
      and the winding numbers and sheets as measured (``None``: those alone are over the bar).
    """
    ours = entry["inherit"]
    node = entry["node_seconds"]
    libigl, numpy_s = _split_seconds(ours)
    unsigned = ours["phases"].get("distance_unsigned") or 0.0
    queries = unsigned + (ours["phases"].get("distance_winding") or 0.0)
    stored = ours["samples"] / ours["exact_queries"]
    bar = BARS.get(entry["name"]) if entry["level"] == 8 else None  # the bars name level 8, as the "met" column

    def needed(part: float, fixed: float):
        """How many times faster ``part`` must run for ``part + fixed`` to meet the bar (None: ``fixed`` misses it)."""
        room = None if bar is None else bar * node - fixed
        return None if room is None or room <= 0 else part / room

    return {
        "libigl": libigl,
        "numpy": numpy_s,
        "stored_fraction": stored,
        "free_engine": numpy_s / node,
        "samples_only": (libigl - queries * (1.0 - stored) + numpy_s) / node,
        "engine_speedup_needed": needed(libigl, numpy_s),
        "engine_speedup_needed_numpy_halved": needed(libigl, numpy_s / 2.0),
        "unsigned_speedup_needed_numpy_free": needed(unsigned, libigl - unsigned),
        "bar": bar,
    }


def _floors_report(entries: list[dict]) -> list[str]:
    """Markdown lines: the floors of :func:`floors` per mesh."""

    def speedup(x):
        return "none suffices" if x is None else f"{x:.1f}×"

    lines = [
        "What no exact-distance engine can change (from the phases of *ours* above): *free engine* is the"
        " build's ratio to the node if libigl's phases (unsigned, winding, sheets) took no time at all;"
        " *samples only* if every query that only decides a split (the test points of cells that stay leaves,"
        " the second look's octant centres) were free and only the stored samples paid; the last two columns"
        " are how many times faster libigl's phases would have to run to meet the bar with the numpy"
        " bookkeeping as measured, and with it halved (*none suffices*: the numpy alone is over the bar);"
        " *|d| alone, numpy free* how many times faster the AABB queries alone (what a closest-point engine"
        " such as fcpw would replace: it has no winding number) would have to run with the numpy free and"
        " the winding numbers and sheets as measured.",
        "",
        "| mesh | bar | libigl s | numpy s | stored samples / queries | free engine | samples only |"
        " engine speed-up needed | same, numpy halved | \\|d\\| alone, numpy free |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e in entries:
        f = floors(e)
        bar = "—" if f["bar"] is None else f"≤ {f['bar']:g}×"
        lines.append(
            f"| {e['name']} | {bar} | {f['libigl']:.2f} | {f['numpy']:.2f} | {f['stored_fraction']:.0%} |"
            f" {f['free_engine']:.2f}× | {f['samples_only']:.2f}× | {speedup(f['engine_speedup_needed'])} |"
            f" {speedup(f['engine_speedup_needed_numpy_halved'])} |"
            f" {speedup(f['unsigned_speedup_needed_numpy_free'])} |"
        )
    return lines


def _ratio_cell(entry: dict, engine: str) -> str:
    ratio = f"{entry[engine]['ratio']:.2f}×"
    return f" **{ratio}** |" if engine == "inherit" else f" {ratio} |"


def _baseline_differs(entries: list[dict]) -> str:
    """A sentence naming the meshes where *before* built another octree (queries, leaves or samples differ)."""
    differ = [e["name"] for e in entries if e.get("baseline_same_octree") is False]
    if not differ:
        return ""
    return (f" *before* builds another ADF of {', '.join(differ)} (its query, leaf or sample count differs):"
            " a deliberate change between the two revisions (e.g. the default sheet thickness near a scan's few sheet"
            " triangles), so compare its phases, not its samples.")


def report(entries: list[dict]) -> list[str]:
    """Markdown lines: the bars, then the per-phase breakdown of the best runs."""
    if not entries:
        return []
    engines = _engines(entries[0])
    label = entries[0].get("baseline_label")
    lines = [
        "## Build speed against Mesh to SDF Grid (issue 12), and where the time goes",
        "",
        "Surface ADFs at level "
        f"{entries[0]['level']} (bunny `--error 1e-4`, Spot and Suzanne 6.45e-4 × the largest extent), each in a"
        " fresh process, round by round alternating "
        + (f"*before* (the builder at {label}), " if label else "")
        + "*ours* (sign inheritance) and the *reference* engine (every sign from the winding number); the node at"
        " the same voxel size. Best of the runs on each side (median in brackets); ours and the reference build"
        " identical ADFs (`tests/test_sign_inheritance.py`), and ours is held bit for bit to main's builder"
        " (`tests/test_build_identity.py`)." + _baseline_differs(entries),
        "",
        "| mesh | triangles | " + " | ".join(f"{ENGINE_NAMES[e]} s" for e in engines) + " | Mesh to SDF Grid s | "
        + " | ".join(f"{ENGINE_NAMES[e]} / node" for e in engines) + " | bar | met |",
        "|---|---|" + "---|" * (2 * len(engines) + 3),
    ]
    for e in entries:
        ours = e["inherit"]
        bar = BARS.get(e["name"])
        met = "—" if bar is None or e["level"] != 8 else ("yes" if ours["ratio"] <= bar else "**no**")
        lines.append(
            f"| {e['name']} | {e['faces']} |"
            + "".join(f" {e[g]['best']:.2f} ({e[g]['median']:.2f}) |" for g in engines)
            + f" {e['node_seconds']:.2f} |"
            + "".join(_ratio_cell(e, g) for g in engines)
            + f" ≤ {bar:g}× | {met} |"
        )
    lines += [
        "",
        "Per phase (seconds, best run): *unsigned* is libigl's AABB (|d|, both cores), *winding* the fast winding"
        " number where no sign could be inherited, *inheritance* deciding which signs are certain"
        " (`core/winding_bound.py`), *sheets* finding zero-thickness parts (two winding numbers per triangle,"
        " `core/sheets.py`), *subdivision* the vectorised octree logic and the test points' deduplication,"
        " *assemble* sorting the leaves and indexing their distinct corners, *threshold* the max-level check"
        " (`core/threshold.py`), *other* what no phase names (a revision without the *threshold* phase counts it"
        " here; one that times a step in two phases, as main before issue 12's overhead work did with the sheet"
        " side masks in both *sheets* and *assemble*, gets a negative *other*); *peak MB* the largest peak RSS"
        " of the build over the runs (above the RSS with the mesh and trees loaded). *sheets* also holds the"
        " sheet leaves' side masks (`core/sheets.py`), on the bunny the largest numpy step now.",
        "",
        "| mesh | engine | unsigned | winding | inheritance | sheets | subdivision | assemble | threshold | other |"
        " exact queries | signs inherited | winding numbers | peak MB |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e in entries:
        for engine in engines:
            r = e[engine]
            ph = r["phases"]
            lines.append(
                f"| {e['name']} | {ENGINE_NAMES[engine]} |"
                + "".join(f" {ph.get(k) or 0.0:.2f} |" for k in PHASES)
                + f" {r.get('other', 0.0):.2f} | {r['exact_queries']} | {r['sign_inherited']} |"
                + f" {r['winding_queries']} | {r.get('peak_build_mb') or float('nan'):.0f} |"
            )
    lines += ["", *_where_the_time_goes(entries), "", *_floors_report(entries)]
    floor = [e for e in entries if e["level"] == 8]
    if floor:
        lines += [
            "",
            "The AABB alone (the *unsigned* column: one exact |d| per sample the builder must know) takes "
            + ", ".join(
                f"{e['name']} {e['inherit']['phases']['distance_unsigned'] / e['node_seconds']:.2f}×"
                for e in floor
            )
            + " the node's whole time in this run: with libigl's tree and this many queries the bars cannot be"
            " reached by a faster sign or less numpy overhead alone; every query decides a split or is a stored"
            " sample (the Frisken test points of the cells that stay leaves decide that they do).",
        ]
    return lines
