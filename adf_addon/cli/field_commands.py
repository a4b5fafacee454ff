"""The ``combine``, ``offset``, ``shell``, ``round`` and ``morph`` subcommands: field operations on ADF files, baked.

Each reads its operand ADFs, checks every option before any work (a bad one
is a one-line error and nothing is written), bakes the result into a new
adaptive ADF (:func:`adf_addon.fields.bake`) and writes it; ``--json``
prints its stats with ``error_vs_field``, the measured max error against the
combined field. Unset ``--max-level`` and ``--error`` take the first
operand's (its level and its absolute threshold).
"""

from __future__ import annotations

import json
from pathlib import Path

from ..core import storage
from ..core.errors import ParameterError
from ..core.stats import summary
from .commands import _check_writable, format_stats
from .progress import ProgressBar


def register(sub) -> None:
    c = sub.add_parser("combine", help="boolean of two or more ADFs (union, intersection, difference), baked")
    c.add_argument("operation", choices=["union", "intersection", "difference"])
    c.add_argument("adfs", nargs="+", metavar="ADF",
                   help="operand ADF .npz files (difference: the first minus the rest)")
    c.add_argument("-o", "--output", required=True, help="output ADF .npz")
    c.add_argument("--blend", type=float, default=0.0, help="blend radius (mesh units): a smooth fillet; 0 sharp")
    c.add_argument("--transforms", default=None,
                   help="JSON file: one 4x4 row-major matrix per operand, into the first operand's space")
    _bake_options(c)
    c.set_defaults(func=combine_command)

    _one_adf_parser(sub, "offset", "grow (positive) or shrink (negative) an ADF's surface, baked", "distance",
                    "offset distance, mesh units (positive grows)", offset_command)
    s = _one_adf_parser(sub, "shell", "hollow an ADF to a wall thickness, baked", "thickness",
                        "wall thickness, mesh units (> 0)", shell_command)
    s.add_argument("--side", choices=["inward", "outward", "centred"], default="inward")
    _one_adf_parser(sub, "round", "round an ADF: out by a radius and back in (fills creases and gaps), baked",
                    "radius", "rounding radius, mesh units (> 0)", round_command)

    m = sub.add_parser("morph", help="blend two ADFs' fields, (1 - t) A + t B, baked")
    m.add_argument("a", help="ADF .npz at t = 0")
    m.add_argument("b", help="ADF .npz at t = 1")
    m.add_argument("t", type=float, help="blend parameter in [0, 1]")
    m.add_argument("-o", "--output", required=True, help="output ADF .npz")
    _bake_options(m)
    m.set_defaults(func=morph_command)


def _bake_options(p) -> None:
    p.add_argument("--max-level", type=int, default=None, help="deepest level (default: the first operand's)")
    p.add_argument("--error", type=float, default=None,
                   help="subdivision threshold, mesh units (default: the first operand's)")
    p.add_argument("--kind", choices=["global", "boundary", "surface"], default=None,
                   help="ADF kind (default: the first operand's)")
    p.add_argument("--json", action="store_true", help="print the stats as JSON (with error_vs_field)")


def _one_adf_parser(sub, name: str, help_text: str, value: str, value_help: str, func):
    """A subcommand that reads one ADF and one number and writes the baked result; returns its parser."""
    p = sub.add_parser(name, help=help_text)
    p.add_argument("adf", help="ADF .npz")
    p.add_argument(value, type=float, help=value_help)
    p.add_argument("-o", "--output", required=True, help="output ADF .npz")
    _bake_options(p)
    p.set_defaults(func=func)
    return p


def _operands(paths: list[str], transforms: str | None) -> list:
    from ..fields import Operand

    adfs = [storage.load(p) for p in paths]
    matrices = [None] * len(adfs)
    if transforms is not None:
        try:
            data = json.loads(Path(transforms).read_text())
        except OSError as exc:
            raise ParameterError(f"cannot read --transforms {transforms}: {exc.strerror or exc}") from None
        except ValueError as exc:
            raise ParameterError(f"--transforms {transforms} is not JSON: {exc}") from None
        if not isinstance(data, list) or len(data) != len(adfs):
            raise ParameterError(f"--transforms must hold a list of {len(adfs)} 4x4 matrices (one per operand), "
                                 f"got {len(data) if isinstance(data, list) else type(data).__name__}")
        matrices = data
    return [Operand(adf, m, name=Path(p).name) for adf, m, p in zip(adfs, matrices, paths, strict=True)]


def _settings(first, args) -> tuple[int, float | None, str]:
    """``(max level, error, kind)`` of a bake: the options given, else the first operand's."""
    level = first.max_level if args.max_level is None else args.max_level
    error = (first.info or {}).get("threshold") if args.error is None else args.error
    return level, error, first.kind if args.kind is None else args.kind


def _bake_and_write(field, first, args) -> dict | None:
    from ..fields import bake

    level, error, kind = _settings(first, args)
    _check_writable(args.output)
    bar = ProgressBar()
    try:
        adf = bake(field, max_level=level, error=error, kind=kind, progress=bar)
    finally:
        bar.close()
    storage.save(adf, args.output)
    stats = summary(adf)
    stats["error_vs_field"] = adf.info.get("error_vs_field")
    stats["bake"] = adf.info.get("bake")
    if args.json:
        return stats
    print(format_stats(stats))
    e = stats["error_vs_field"] or {}
    if e.get("max") is not None:
        print(f"error vs field   max {e['max']:.3g}, p99 {e['p99']:.3g} at {e['points']} points near the surface")
    return None


def combine_command(args) -> dict | None:
    from ..fields import combine

    operands = _operands(args.adfs, args.transforms)
    field = combine(args.operation, operands, blend=args.blend)
    return _bake_and_write(field, operands[0].adf, args)


def offset_command(args) -> dict | None:
    from ..fields import offset

    (operand,) = _operands([args.adf], None)
    return _bake_and_write(offset(operand, args.distance), operand.adf, args)


def shell_command(args) -> dict | None:
    from ..fields import shell

    (operand,) = _operands([args.adf], None)
    return _bake_and_write(shell(operand, args.thickness, args.side), operand.adf, args)


def round_command(args) -> dict | None:
    from ..fields import round_off

    (operand,) = _operands([args.adf], None)
    level, error, _kind = _settings(operand.adf, args)
    _check_writable(args.output)
    bar = ProgressBar()
    try:
        field = round_off(operand, args.radius, max_level=level, error=error, progress=bar)
    finally:
        bar.close()
    return _bake_and_write(field, operand.adf, args)


def morph_command(args) -> dict | None:
    from ..fields import morph

    a, b = _operands([args.a, args.b], None)
    return _bake_and_write(morph(a, b, args.t), a.adf, args)
