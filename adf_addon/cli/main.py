"""Argument parsing and dispatch of ``python -m adf_addon``.

Every user error (bad argument, unreadable file, invalid parameter) ends in a
one-line ``error: ...`` on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys

from ..core.errors import ADFError
from . import commands, export_commands, field_commands

EXIT_USER_ERROR = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage dump
        raise _UsageError(message)


class _UsageError(Exception):
    pass


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="python -m adf_addon", description="Build, inspect and render adaptively sampled distance fields."
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    b = sub.add_parser("build", help="build an ADF of a mesh file")
    b.add_argument("mesh", help="mesh file (obj, ply, stl, off, glb, gltf) or 'demo:NAME' for a generated shape")
    b.add_argument("-o", "--output", required=True, help="output .npz")
    b.add_argument("--kind", choices=["global", "boundary", "surface"], default="surface")
    b.add_argument("--max-level", type=int, default=None, help="deepest octree level, 0..12 (default 8)")
    b.add_argument("--error", type=float, default=None, help="subdivision error threshold (mesh units)")
    b.add_argument(
        "--target-error",
        type=float,
        default=None,
        help="desired max error near the surface (mesh units): the trade-off model picks the level"
        " (--max-level is then a ceiling) and the threshold",
    )
    b.add_argument("--surface-tolerance", type=float, default=0.1, help="surface ADFs: tolerated |error|/|d|")
    b.add_argument("--max-memory", type=float, default=None, help="memory budget in MiB (default 2048)")
    b.add_argument(
        "--crack-free",
        action="store_true",
        help="make the field continuous across coarse/fine leaves (T-junction samples constrained)",
    )
    b.add_argument(
        "--thickness",
        type=float,
        default=None,
        help="full thickness (mesh units) of the thin shell given to sheets — zero-thickness and sub-cell-thin"
        " parts (default: 0.05 finest cell; 0: off, sheets vanish)",
    )
    b.add_argument("--error-points", type=int, default=100_000, help="fresh random points for the error measurement")
    b.add_argument("--progressive", action="store_true",
                   help="build coarse to fine (level 4, 6, ... up to --max-level, one distance tree) and print one "
                        "JSON line per landed level: level, seconds, leaves, measured error")
    b.add_argument("--keep-source", action="store_true",
                   help="also store the mesh and the float64 samples, so 'rebuild' can update the ADF after an edit"
                        " by re-sampling only what changed")
    b.add_argument("--json", action="store_true", help="print the stats as JSON")
    b.set_defaults(func=commands.build_command)

    r = sub.add_parser("rebuild", help="the ADF of an edited mesh from the previous ADF (built with --keep-source),"
                                       " re-sampling only the cells the edit can reach; the same ADF as a full build")
    r.add_argument("previous", help="previous ADF .npz (written by build --keep-source or by rebuild)")
    r.add_argument("mesh", help="the edited mesh file (or 'demo:NAME')")
    r.add_argument("-o", "--output", required=True, help="output .npz (keeps its source, so edits chain)")
    r.add_argument("--error-points", type=int, default=0, help="fresh random points for an error measurement (0: none)")
    r.add_argument("--json", action="store_true", help="print the stats as JSON, with 'seconds' and 'cells_resampled'")
    r.set_defaults(func=commands.rebuild_command)

    s = sub.add_parser("sample", help="evaluate an ADF at points")
    s.add_argument("adf", help="ADF .npz")
    s.add_argument("points", help="(N, 3) float .npy, mesh coordinates")
    s.add_argument("-o", "--output", required=True, help="output (N,) float .npy")
    s.add_argument("--gpu", action="store_true", help="evaluate with the GLSL query on the GPU (moderngl)")
    s.add_argument("--gradient", action="store_true", help="write (N, 3) gradients instead of distances")
    s.set_defaults(func=commands.sample_command)

    st = sub.add_parser("stats", help="print the stats of an ADF")
    st.add_argument("adf", help="ADF .npz")
    st.add_argument("--json", action="store_true")
    st.set_defaults(func=commands.stats_command)

    export_commands.register(sub)  # mesh, vdb
    field_commands.register(sub)  # combine, offset, shell, morph

    _register_optional(sub)
    return parser


def _register_optional(sub) -> None:
    """Subcommands whose modules may pull in GL: registered without importing GL."""
    try:
        from . import render
    except ImportError:
        return
    render.register(sub)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        result = args.func(args)
    except _UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except ADFError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    if isinstance(result, dict):
        print(json.dumps(result, indent=2, sort_keys=True))
    return 0
