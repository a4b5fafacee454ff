"""The live stack, measured: its frame time against one ADF's, and its hits against its bake's.

    python -m benchmarks.stack [--quick] [--out DIR]

Operands built from generated closed meshes at level 8 (``--quick``: 6): a sphere, a torus, a cube, a cylinder.
Scenes: the sphere alone as a one-operand stack (the stack tracer's own cost against the single-ADF tracer's),
two operands (a smooth union, blend 0.15) and four (the smooth union, a union with the cube, the cylinder cut
out), the base object's space holding the sphere at the origin. Each scene is drawn live by the
stack tracer (``adf_addon/gl/stack_renderer.py``: the four packs in shared textures) and its bake
(``fields.bake`` at the same level) by the single-ADF tracer, same camera, same run, 512^2 (``--quick``:
192^2) on this machine's GL (Mesa llvmpipe here), from three views. The figures: the frame-time ratio
stack / bake (the issue: a 4-operand stack <= 2.5x one ADF's) and the silhouette IoU (>= 0.995); also the
ratio to the sphere alone, and iterations per hit ray.

Writes ``stack[-quick].json`` and ``.md`` and one picture of each scene into ``--out`` (default
``docs/benchmarks``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import trimesh

from adf_addon.core import BuildParams, Mesh, build
from adf_addon.fields import Operand, bake
from adf_addon.fields.stack import Stack, Step
from adf_addon.gl.renderer import TraceRenderer
from adf_addon.gl.stack_renderer import StackRenderer
from adf_addon.shading import camera as cam
from adf_addon.shading.png import write_png

from ..common.provenance import git_revision, machine, versions
from ..common.report_files import write_report

VIEWS = ("iso", "front", "top")
#: Timed draws of each renderer per view, interleaved (the figure is the best; ``--quick``: one).
ROUNDS = 10


def _moved(x, y, z):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def operands(level: int) -> dict:
    meshes = {"sphere": trimesh.creation.icosphere(5, 1.0), "torus": trimesh.creation.torus(1.0, 0.3, 128, 64),
              "cube": trimesh.creation.box((1.2, 1.2, 1.2)), "cylinder": trimesh.creation.cylinder(0.35, 3.0, 96)}
    return {k: build(Mesh.from_arrays(m.vertices, m.faces), BuildParams(max_level=level)) for k, m in meshes.items()}


def scenes(adfs: dict) -> dict:
    sphere, torus = Operand(adfs["sphere"], name="sphere"), Operand(adfs["torus"], _moved(0.8, 0.0, 0.2), "torus")
    cube = Operand(adfs["cube"], _moved(-0.9, 0.2, -0.3), "cube")
    cylinder = Operand(adfs["cylinder"], name="cylinder")
    return {
        "1 operand: the sphere (no step)": Stack((sphere,), ()),
        "2 operands: sphere ∪ torus (blend 0.15)": Stack((sphere, torus), (Step("union", 1, blend=0.15),)),
        "4 operands: sphere ∪ torus (blend 0.15) ∪ cube − cylinder": Stack(
            (sphere, torus, cube, cylinder),
            (Step("union", 1, blend=0.15), Step("union", 2), Step("difference", 3))),
    }


def _ms(image) -> float:
    return 1e3 * float(image.gpu_seconds)


def _interleaved(renderers, camera, size, rounds: int):
    """One image per renderer, its ``gpu_seconds`` the best of ``rounds`` finish()-bracketed draws taken in turn with
    the others' (this machine is shared: load only ever adds time, and a burst of it falls on every renderer
    alike, not on one of them; a first draw compiles nothing then, each renderer having drawn before)."""
    images = [r.render(camera, size) for r in renderers]  # warm: llvmpipe compiles a program on its first draw
    best = [float("inf")] * len(renderers)
    for _ in range(rounds):
        for k, r in enumerate(renderers):
            best[k] = min(best[k], r.render(camera, size).gpu_seconds)
    for image, seconds in zip(images, best, strict=True):
        image.gpu_seconds = seconds
    return images


def measure(name: str, stack: Stack, level: int, size, out: Path, alone: TraceRenderer, rounds: int = ROUNDS) -> dict:
    t = time.perf_counter()
    live = StackRenderer(stack)
    setup = time.perf_counter() - t
    plain = StackRenderer(stack, cone=False)  # every ray from its box entry: what the cone pass saves
    t = time.perf_counter()
    baked_adf = bake(stack.field(), max_level=level)
    bake_seconds = time.perf_counter() - t
    baked = TraceRenderer(baked_adf, layout="auto")
    frame = live.frame
    rows = []
    for view in VIEWS:
        camera = cam.frame_bounds(frame.origin + frame.box[0] * frame.size,
                                  frame.origin + frame.box[1] * frame.size, view)
        a, b, c, p = _interleaved((live, baked, alone, plain), camera, size, rounds)
        iou = float((a.hit_mask & b.hit_mask).sum() / max((a.hit_mask | b.hit_mask).sum(), 1))
        rows.append({"view": view, "stack_ms": _ms(a), "bake_ms": _ms(b), "sphere_alone_ms": _ms(c),
                     "no_cone_ms": _ms(p), "cone_same_hits": bool(np.array_equal(a.hit_mask, p.hit_mask)),
                     "ratio_to_bake": _ms(a) / _ms(b), "ratio_to_sphere": _ms(a) / _ms(c), "iou": iou,
                     "stack_iterations": float(a.stats[..., 0][a.hit_mask].mean()),
                     "bake_iterations": float(b.stats[..., 0][b.hit_mask].mean()),
                     "capped": int((a.status == 3).sum())})
        if view == "iso":
            picture = f"stack-{len(stack.operands)}-operands.png"
            if len(stack.operands) > 1:
                write_png(str(out / picture), a.color)
    shared_bytes = live.shared.bytes
    live.release()
    plain.release()
    baked.release()
    return {"scene": name, "operands": len(stack.operands), "steps": len(stack.steps), "rows": rows,
            "renderer_setup_seconds": setup, "bake_seconds": bake_seconds, "bake_leaves": baked_adf.leaf_count,
            "picture": picture, "shared_texture_bytes": shared_bytes}


def report(doc: dict) -> str:
    lines = [f"# The live stack's frames (issue 23){' — quick' if doc['quick'] else ''}", "",
             f"Revision `{doc['revision']}`, {doc['machine'].get('cpus', '?')} cores; GL: {doc['gl']}. "
             f"Level {doc['level']}, {doc['size'][0]}×{doc['size'][1]}, best of {doc.get('rounds', ROUNDS)} "
             "finish()-bracketed draws, the renderers' draws interleaved. `python -m benchmarks.stack` (see its "
             "docstring).", "",
             "| scene | view | stack ms | without the cone pass ms | bake ms | sphere alone ms | stack / bake "
             "| stack / sphere | IoU vs bake | iterations (stack / bake) | capped |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in doc["scenes"]:
        for r in s["rows"]:
            lines.append(f"| {s['scene']} | {r['view']} | {r['stack_ms']:.1f} | {r['no_cone_ms']:.1f} | "
                         f"{r['bake_ms']:.1f} | "
                         f"{r['sphere_alone_ms']:.1f} | {r['ratio_to_bake']:.2f}× | {r['ratio_to_sphere']:.2f}× | "
                         f"{r['iou']:.4f} | {r['stack_iterations']:.1f} / {r['bake_iterations']:.1f} | {r['capped']} |")
    four = [r for s in doc["scenes"] if s["operands"] == 4 for r in s["rows"]]
    one = [r for s in doc["scenes"] if s["operands"] == 1 for r in s["rows"]]
    worst = max(r["ratio_to_bake"] for r in four)
    steps = [r["stack_iterations"] / r["bake_iterations"] for s in doc["scenes"] if s["operands"] > 1
             for r in s["rows"]]
    two = [r for s in doc["scenes"] if s["operands"] == 2 for r in s["rows"]]
    four_over_two = sum(r["stack_ms"] for r in four) / sum(r["stack_ms"] for r in two)
    lowest = min(r["iou"] for s in doc["scenes"] for r in s["rows"])
    saved = [1.0 - r["stack_ms"] / r["no_cone_ms"] for r in four]
    same = all(r["cone_same_hits"] for s in doc["scenes"] for r in s["rows"])
    lines += ["", "Figures (issue 23):", "",
              f"- 4 operands, frame time against one ADF's (the stack's bake, the same picture): worst "
              f"**{worst:.2f}×**; the bar is 2.5× — {'met' if worst <= 2.5 else '**not met**'}.",
              f"- Live against its bake, every scene and view: IoU ≥ **{lowest:.4f}** (bar 0.995) — "
              f"{'met' if lowest >= 0.995 else '**not met**'}.",
              f"- The cone pass (one cone per 4 × 4 block finds how far its rays are clear, `shaders/stack_cone`) "
              f"takes {100 * min(saved):.0f}–{100 * max(saved):.0f}% off the 4-operand frames, its own draw "
              f"included; hits {'identical to' if same else '**not** identical to'} the tracer's without it, every "
              "scene and view.",
              f"- What the frames pay for: the same ADF as a one-operand stack takes "
              f"{min(r['ratio_to_sphere'] for r in one):.2f}–{max(r['ratio_to_sphere'] for r in one):.2f}× the "
              "single-ADF tracer's frame, and the stacks of 2 and 4 take "
              f"{min(steps):.1f}–{max(steps):.1f}× their bakes' iterations per hit (counted from where the cone pass "
              "starts them), so the rest is the cost of a trip, not the number of trips: the bounds of every "
              "operand, two passes of the steps, one read through a library indexed by the operand at run time, "
              "and at a seam the gradients of the operands there for the normal. Reading only the operands a point "
              f"depends on, 4 operands take {four_over_two:.2f}× the frame of 2 (same views). What llvmpipe "
              "charges for beyond the arithmetic (arrays indexed at run time, code compiled in but never run): "
              "`docs/architecture.md`, the live operation stack.", ""]
    lines += ["Pictures (live, iso): " + ", ".join(f"![{s['scene']}]({s['picture']})" for s in doc["scenes"]
                                               if s["operands"] > 1), ""]
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", default="docs/benchmarks")
    args = parser.parse_args(argv)
    level, size = (6, (192, 192)) if args.quick else (8, (512, 512))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    adfs = operands(level)
    alone = TraceRenderer(adfs["sphere"], layout="auto")
    doc = {"quick": args.quick, "level": level, "size": list(size), "revision": git_revision(), "machine": machine(),
           "versions": versions(), "gl": alone.ctx.info["GL_RENDERER"],
           "rounds": 1 if args.quick else ROUNDS,
           "scenes": [measure(name, stack, level, size, out, alone, 1 if args.quick else ROUNDS)
                      for name, stack in scenes(adfs).items()]}
    stem = "stack-quick" if args.quick else "stack"
    write_report(out, stem, doc, report(doc))
    print(report(doc))
