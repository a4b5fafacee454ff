"""PNG plots of the trade-off (matplotlib, Agg backend): band max error vs memory / build time / frame time.

One panel per mesh, log-log. Per kind: every measured configuration as a
faint dot and the kind's own Pareto front as a line (its "curve"); the Pareto
front over all kinds is ringed in black. The dense grid is the grey squares
(one per level), and on the memory plot Blender's narrow-band OpenVDB grid is
a triangle at the error a grid of exact samples has at that voxel size.
"""

from __future__ import annotations

import math
from pathlib import Path

from . import analysis as ta

COLORS = {"boundary": "tab:blue", "surface": "tab:orange", "global": "tab:green"}


def _axes(n: int):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = min(4, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.6 * rows), squeeze=False)
    return plt, fig, [ax for row in axes for ax in row]


def _panel(ax, data: dict, name: str, metric: str) -> None:
    label, fn = ta.METRICS[metric]
    rows = ta.measured(ta.of(data["rows"], name=name))
    for kind, color in COLORS.items():
        mine = [r for r in ta.of(rows, kind=kind) if fn(r) is not None and ta.band_max(r) is not None]
        if not mine:
            continue
        ax.scatter([fn(r) for r in mine], [ta.band_max(r) for r in mine], s=10, color=color, alpha=0.35)
        front = ta.front_rows(mine, metric)
        ax.plot([fn(r) for r in front], [ta.band_max(r) for r in front], "-o", ms=3, color=color, label=kind)
    front = ta.front_rows(rows, metric)
    ax.scatter([fn(r) for r in front], [ta.band_max(r) for r in front], s=60, facecolors="none",
               edgecolors="black", linewidths=1.0, label="Pareto front", zorder=5)
    dense = [r for r in ta.of(data["dense"], name=name) if fn(r) is not None]
    if dense:
        ax.plot([fn(r) for r in dense], [ta.band_max(r) for r in dense], "s--", ms=4, color="grey",
                label="dense grid")
    if metric == "memory":
        _vdb(ax, data, name)
    if metric == "build":
        _field_peers(ax, data, name)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_title(name, fontsize=10)
    ax.set_xlabel(label, fontsize=8)
    ax.set_ylabel("band max error / size", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, which="both", alpha=0.2)


def _vdb(ax, data: dict, name: str) -> None:
    xs, ys = [], []
    for p in ta.of(data["blender"], name=name):
        err, _ = ta.peer_error(data, name, p["level"])
        if err is not None and p.get("grid_mem_bytes"):
            xs.append(p["grid_mem_bytes"] / ta.MiB)
            ys.append(err / _extent(data, name))
    if xs:
        ax.scatter(xs, ys, marker="^", s=25, color="purple", label="OpenVDB band (Blender)")


PEER_STYLE = {"mesh_to_sdf_grid": ("^", "purple", "Mesh to SDF Grid (Blender)"),
              "openvdb": ("D", "saddlebrown", "OpenVDB mesh-to-level-set")}


def _field_peers(ax, data: dict, name: str) -> None:
    """The peers' build time against their band max error, measured like ours (``field_peers``)."""
    for peer, (marker, color, label) in PEER_STYLE.items():
        rows = [p for p in data.get("field_peers", []) if p["name"] == name and p["peer"] == peer
                and (p["error"]["band"] or {}).get("max") is not None]
        if rows:
            ax.plot([p["seconds"] for p in rows], [p["error"]["band"]["max"] / _extent(data, name) for p in rows],
                    marker=marker, ms=5, ls=":", color=color, label=label)


def _extent(data: dict, name: str) -> float:
    return next(r["extent"] for r in data["rows"] if r["name"] == name)


def write_plots(data: dict, out: Path, stem: str) -> dict[str, Path]:
    """Write ``{stem}-memory.png``, ``{stem}-build.png``, ``{stem}-frame.png``; returns metric -> path."""
    meshes = ta.names(data)
    paths = {}
    for metric in ta.METRICS:
        plt, fig, axes = _axes(len(meshes))
        for ax, name in zip(axes, meshes, strict=False):
            _panel(ax, data, name, metric)
        for ax in axes[len(meshes):]:
            ax.axis("off")
        handles, labels = axes[0].get_legend_handles_labels()
        ncol = len(labels) if len(meshes) >= 3 else 4
        fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
        fig.suptitle(f"Band max error vs {ta.METRICS[metric][0]}", fontsize=11)
        fig.tight_layout(rect=(0, 0.08 if ncol < len(labels) else 0.05, 1, 0.95))
        path = Path(out) / f"{stem}-{metric}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths[metric] = path
    return paths
