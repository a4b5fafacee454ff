"""The live operation stack's tracer: shared textures, generated GLSL, and pictures against the stack's bake."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from adf_addon.core.build import build
from adf_addon.core.errors import ParameterError
from adf_addon.core.mesh import Mesh
from adf_addon.core.params import BuildParams
from adf_addon.fields import Operand, bake
from adf_addon.fields.stack import Stack, Step, skip_margins
from adf_addon.gpu import pack
from adf_addon.gpu.stack_pack import MAX_OPERANDS, stack_pack
from adf_addon.gpu.texture_layout import TextureLimitError
from adf_addon.shading import camera as cam
from adf_addon.shading.errors import ShaderInterfaceError
from adf_addon.shading.interface import load_program
from adf_addon.shading.stack_program import stack_interface, stack_shape
from adf_addon.shading.ubo import pack_block
from tests.conftest import require_gl

LEVEL = 6
SIZE = (160, 160)


def _adf(tm, level=LEVEL):
    return build(Mesh.from_arrays(tm.vertices, tm.faces), BuildParams(max_level=level))


@pytest.fixture(scope="module")
def shapes():
    return {"sphere": _adf(trimesh.creation.icosphere(4, 1.0)),
            "torus": _adf(trimesh.creation.torus(1.0, 0.3, 64, 32)),
            "box": _adf(trimesh.creation.box((1.2, 1.2, 1.2))),
            "cylinder": _adf(trimesh.creation.cylinder(0.35, 3.0, 48))}


def _moved(x, y=0.0, z=0.0):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def _camera(frame, view="iso"):
    return cam.frame_bounds(frame.origin + frame.box[0] * frame.size, frame.origin + frame.box[1] * frame.size, view)


def _iou(a, b):
    return float((a & b).sum() / max((a | b).sum(), 1))


# ------------------------------------------------------------------ the block and the generated bodies
def test_uniform_block_arrays_pack_each_element():
    block = load_program("stack_trace").block("stack")
    names = [m.name for m in block.members]
    assert block.size == sum(m.size for m in block.members) and block.size % 16 == 0
    assert block.members[names.index("op_to_u")].count == MAX_OPERANDS
    assert "op_to_u[8]" in block.typedef_source()
    values = {m.name: [[0] * 4] * m.count if m.type.glsl.endswith("vec4") and m.count > 1 else
              [np.eye(4)] * m.count if m.count > 1 else [0.0] * 4 for m in block.members}
    values["op_a"] = [[i, 2 * i, 3 * i, 4 * i] for i in range(MAX_OPERANDS)]
    data = pack_block(block, values)
    offset = block.offsets[names.index("op_a")]
    assert np.array_equal(np.frombuffer(data[offset:offset + 16 * MAX_OPERANDS], np.int32).reshape(-1, 4)[3],
                          [3, 6, 9, 12])
    with pytest.raises(ParameterError, match="needs 8 elements"):
        pack_block(block, {**values, "op_a": values["op_a"][:3]})


def test_arrays_only_of_vec4_sized_types(tmp_path):
    (tmp_path / "bad.program.json").write_text(
        '{"vertex": ["v.glsl"], "fragment": ["f.glsl"], "fragment_outputs": [{"name": "c", "type": "vec4"}],'
        ' "uniform_blocks": [{"type": "B", "name": "b", "members": [{"name": "x", "type": "float", "count": 4}]}]}')
    (tmp_path / "v.glsl").write_text("void main() {}\n")
    (tmp_path / "f.glsl").write_text("void main() {}\n")
    with pytest.raises(ShaderInterfaceError, match="arrays must be of vec4"):
        load_program(str(tmp_path / "bad.program.json"))


def test_one_library_copy_reads_any_operand(shapes):
    packs = [pack(shapes["sphere"]), pack(shapes["torus"], layout="grid")]
    stack = Stack((Operand(shapes["sphere"]), Operand(shapes["torus"], _moved(0.8))), (Step("union", 1),))
    shape = stack_shape(stack, [p.uniforms for p in packs])
    iface = stack_interface(load_program("stack_trace"), shape)  # validates the generated bodies too
    generated = dict(iface.generated_fragment)
    library = generated["adf_query.glsl and adf_leaf.glsl for any operand"]
    # The union of the operands' paths: the sphere's 16-bit brick pack (8), the torus's grid (1, level 6).
    assert "#define ADF_QUERY_PATHS 9" in library
    assert "texelFetch(adf_" not in library  # every fetch reads a shared texture at the operand's base
    assert "float adf_distance(int stack_op, vec3 u" in library and "adf_query(stack_op, u, level, probes)" in library
    assert "#define adf_max_level (stack.op_a[stack_op].x)" in library
    steps = generated["stack operands and steps"]
    # One read for any operand: defined once, called by the march's read (stack_read_leaf, once per trip), by the
    # normal's full evaluation and by its gradient; never once per operand.
    assert "const int STACK_N = 2;" in steps and steps.count("stack_read(") == 4
    assert steps.count("stack_read_leaf(") == 2
    names = [name for name, _ in iface.sources("fragment")]
    assert names[-1].name == "stack_trace.frag.glsl" and len(names) == 7 + 2


def _stack_sources(shape) -> dict:
    """name -> text of every source of the stack's two programs: the generated bodies and the fragment bodies."""
    from adf_addon.shading.stack_program import CONE_PROGRAM
    out = {}
    for name in ("stack_trace", CONE_PROGRAM):
        iface = stack_interface(load_program(name), shape)
        out.update(dict(iface.generated_fragment))
        out.update({path.name: text for path, text in iface.sources("fragment")})
    return out


def test_no_operand_array_is_indexed_at_run_time(shapes):
    """Every array of the operands (``[STACK_N]``) is indexed by a literal only: llvmpipe keeps an array indexed at
    run time anywhere (a loop counter included) in memory for its whole life, every access a gather, which cost the
    4-operand frame about a fifth of its time (docs/benchmarks/stack.md)."""
    import re

    from adf_addon.shading.glsl_scan import strip_comments

    packs = [pack(shapes[k]) for k in ("sphere", "torus", "box", "cylinder")]
    stack = Stack(tuple(Operand(shapes[k], _moved(0.3 * i)) for i, k in enumerate(("sphere", "torus", "box",
                                                                                  "cylinder"))),
                  (Step("union", 1, blend=0.1), Step("difference", 2), Step("intersection", 3), Step("offset", None,
                                                                                                    distance=0.01)))
    sources = _stack_sources(stack_shape(stack, [p.uniforms for p in packs]))
    text = "\n".join(strip_comments(t) for t in sources.values())
    arrays = set(re.findall(r"\b(?:float|int|[iu]?vec[234])\s+(\w+)\[STACK_N\]", text))
    assert {"span", "at", "enter", "v", "lo", "hi", "cv", "cr", "ct", "g"} <= arrays, arrays
    indices = [(name, index) for name, index in re.findall(r"(?<![.\w])(\w+)\[([^\]]*)\]", text) if name in arrays]
    assert indices and all(re.fullmatch(r"\d+|STACK_N", index) for _, index in indices), \
        sorted({(n, i) for n, i in indices if not re.fullmatch(r"\d+|STACK_N", i)})


def _compiled(text: str, leaf_solve: bool) -> str:
    """``text`` with its ``#if STACK_LEAF_SOLVE`` / ``#if !STACK_LEAF_SOLVE`` blocks resolved (other directives
    kept)."""
    kept, stack = [], []
    for line in text.splitlines():
        word = line.strip().split(" ")[0] if line.strip().startswith("#") else ""
        if word == "#if":
            cond = line.split("/*")[0].split()[1]
            stack.append({"STACK_LEAF_SOLVE": leaf_solve, "!STACK_LEAF_SOLVE": not leaf_solve}.get(cond))
            continue
        if word == "#else" and stack:
            stack[-1] = None if stack[-1] is None else not stack[-1]
            continue
        if word == "#endif" and stack:
            stack.pop()
            continue
        if all(c is not False for c in stack):
            kept.append(line)
    return "\n".join(kept)


def test_one_normal_path_is_compiled_in():
    """The tracer compiles either the gradients through the steps (no sheet operands) or the central differences
    (sheet operands), never both: llvmpipe paid about 12 % of a 4-operand frame for the differences' code beside
    the gradients, though it never ran."""
    body = load_program("stack_trace").sources("fragment")[-1][1]
    with_solve, without = _compiled(body, True), _compiled(body, False)
    assert "stack_gradient(" in with_solve and "stack_field(" not in with_solve
    assert "stack_field(" in without and "stack_gradient(" not in without


# ------------------------------------------------------------------ shared textures
def test_shared_textures_hold_each_pack_at_its_base(shapes):
    packs = [pack(shapes["sphere"]), pack(shapes["torus"], layout="grid"), pack(shapes["box"], layout="hash")]
    shared = stack_pack(packs)
    for p, rows in zip(packs, shared.rows, strict=True):
        leaves = np.asarray(p.textures["adf_leaves"])
        r = rows["op_rows"][1]
        block = shared.textures["stack_leaves"][r:r + leaves.shape[0], :leaves.shape[1], :leaves.shape[2]]
        assert np.array_equal(block, leaves.astype(np.float32) / 65535.0 if leaves.dtype == np.uint16 else leaves)
        grid = np.asarray(p.textures["adf_grid"])
        z = rows["op_bases"][2]
        got = shared.textures["stack_grid"][z:z + grid.shape[0], :grid.shape[1], :grid.shape[2], :grid.shape[3]]
        want = grid.astype(np.float32) / 65535.0 if grid.dtype == np.uint16 else grid
        assert np.array_equal(got, want)  # a 16-bit grid beside a float one is widened, exactly
        assert rows["op_a"][0] == p.uniforms["adf_max_level"]
    assert shared.textures["stack_grid"].dtype == np.float32
    with pytest.raises(TextureLimitError, match="beyond this GPU's 64"):
        stack_pack(packs, limits={"2d": 64})
    with pytest.raises(TextureLimitError, match="1 to 8"):
        stack_pack(packs * 3)


# ------------------------------------------------------------------ the stack's description
def test_steps_check_their_options(shapes):
    sphere, torus = Operand(shapes["sphere"]), Operand(shapes["torus"], _moved(0.8))
    cases = [
        (Step("morph", 1, t=1.5), "within \\[0, 1\\]"),
        (Step("shell", thickness=0.0), "thickness must be positive"),
        (Step("shell", thickness=-0.1), "thickness must be positive"),
        (Step("union", 1, blend=50.0), "not smaller than the smallest operand"),
        (Step("offset", distance=-5.0), "shrinks the object"),
    ]
    for step, message in cases:
        with pytest.raises(ParameterError, match=message):
            Stack((sphere, torus), (step,)).validate()
    with pytest.raises(ParameterError, match="names operand 3"):
        Stack((sphere, torus), (Step("union", 3),))
    with pytest.raises(ParameterError, match="unknown stack operation"):
        Step("carve", 1)
    with pytest.raises(ParameterError, match="needs an operand"):
        Step("difference")
    with pytest.raises(ParameterError, match="unknown shell side"):
        Step("shell", thickness=0.1, side="both")


def test_skip_margins_follow_the_steps(shapes):
    a, b, c = (Operand(shapes[k]) for k in ("sphere", "torus", "box"))
    stack = Stack((a, b, c), (Step("union", 1, blend=0.2), Step("offset", distance=0.05), Step("difference", 2)))
    margins = skip_margins(stack)
    assert margins[0] == pytest.approx(1.5 * 0.2 + 0.05)  # the base: every step after it
    assert margins[1] == pytest.approx(1.5 * 0.2 + 0.05)
    assert margins[2] == pytest.approx(0.0)
    morphing = Stack((a, b, c), (Step("union", 2), Step("morph", 1, t=0.3)))
    assert skip_margins(morphing) == [None, None, None]  # a morph reads its operands everywhere


# ------------------------------------------------------------------ pictures
def _live_and_baked(stack, settings=None, view="iso", level=LEVEL):
    from adf_addon.gl.renderer import TraceRenderer
    from adf_addon.gl.stack_renderer import StackRenderer

    live = StackRenderer(stack)
    camera = _camera(live.frame, view)
    image = live.render(camera, SIZE, settings)
    baked = TraceRenderer(bake(stack.field(), max_level=level), layout="auto").render(camera, SIZE, settings)
    live.release()
    return image, baked


@pytest.mark.parametrize("steps", [
    (Step("union", 1, blend=0.2),),
    (Step("difference", 1),),
    (Step("intersection", 1, blend=0.1),),
    (Step("union", 1), Step("offset", distance=0.08)),
    (Step("union", 1), Step("shell", thickness=0.1, side="centred")),
    (Step("morph", 1, t=0.4),),
], ids=["smooth-union", "difference", "smooth-intersection", "offset", "shell", "morph"])
def test_live_stack_draws_what_its_bake_holds(shapes, steps):
    require_gl()
    stack = Stack((Operand(shapes["sphere"]), Operand(shapes["torus"], _moved(0.7, 0.0, 0.2))), steps)
    image, baked = _live_and_baked(stack)
    assert image.hit_mask.sum() > 1000
    assert _iou(image.hit_mask, baked.hit_mask) >= 0.99


def test_four_operands_mixed_layouts_against_the_bake(shapes):
    """Four operands in three layouts (brick, grid, hash), a smooth union, a union and a cut."""
    require_gl()
    from adf_addon.gl.renderer import TraceRenderer
    from adf_addon.gl.stack_renderer import StackRenderer

    ops = (Operand(shapes["sphere"]), Operand(shapes["torus"], _moved(0.8, 0.0, 0.2)),
           Operand(shapes["box"], _moved(-0.9, 0.2, -0.3)), Operand(shapes["cylinder"]))
    stack = Stack(ops, (Step("union", 1, blend=0.15), Step("union", 2), Step("difference", 3)))
    packs = [pack(ops[0].adf), pack(ops[1].adf, layout="grid"), pack(ops[2].adf, layout="hash"), pack(ops[3].adf)]
    live = StackRenderer(stack, packs=packs)
    baked = TraceRenderer(bake(stack.field(), max_level=LEVEL), layout="auto")
    for view in ("iso", "top"):
        camera = _camera(live.frame, view)
        assert _iou(live.render(camera, SIZE).hit_mask, baked.render(camera, SIZE).hit_mask) >= 0.99


def test_moving_an_operand_redraws_without_a_compile(shapes):
    require_gl()
    from adf_addon.gl.stack_renderer import StackRenderer

    a, b = shapes["sphere"], shapes["torus"]
    stack = Stack((Operand(a), Operand(b, _moved(0.7))), (Step("union", 1, blend=0.2),))
    live = StackRenderer(stack)
    camera = cam.frame_bounds((-2.0, -2.0, -2.0), (2.0, 2.0, 2.0), "front")  # centred: a mirror is a flip
    before = live.render(camera, SIZE).hit_mask
    program = live.prog.program
    live.set_stack(Stack((Operand(a), Operand(b, _moved(-0.7))), (Step("union", 1, blend=0.2),)))
    after = live.render(camera, SIZE).hit_mask
    assert live.prog.program is program
    assert _iou(before, np.fliplr(after)) > 0.97 and _iou(before, after) < 0.9  # the torus moved to the other side
    live.set_stack(Stack((Operand(a), Operand(b, _moved(-0.7))), (Step("union", 1, blend=0.6),)))
    wider = live.render(camera, SIZE)
    assert live.prog.program is program and not np.array_equal(wider.hit_mask, after)  # another fillet
    with pytest.raises(ParameterError, match="another shape"):
        live.set_stack(Stack((Operand(a), Operand(b)), (Step("difference", 1),)))
    live.release()


def test_rays_that_miss_an_operands_box_read_none_of_it(shapes):
    require_gl()
    from adf_addon.gl.stack_renderer import StackRenderer

    a, b = shapes["sphere"], shapes["torus"]
    alone = StackRenderer(Stack((Operand(a),), ()))
    camera = _camera(alone.frame, "front")
    one = alone.render(camera, SIZE)
    pair = StackRenderer(Stack((Operand(a), Operand(b, _moved(6.0))), (Step("union", 1),)))
    two = pair.render(camera, SIZE)
    seen = two.hit_mask
    assert np.array_equal(one.hit_mask, two.hit_mask)
    # The pair's cube is another, so its rays take other steps; but no step reads more than the sphere's
    # fetches: the torus, whose box these rays miss, costs them none.
    per_step = two.stats[..., 1][seen] / two.stats[..., 0][seen]
    assert per_step.max() <= (one.stats[..., 1][seen] / one.stats[..., 0][seen]).max()
    alone.release()
    pair.release()


def test_iterations_and_levels_views_on_a_stack(shapes):
    require_gl()
    from adf_addon.gl.stack_renderer import StackRenderer
    from adf_addon.shading.palette import iteration_color, level_color
    from adf_addon.shading.trace_settings import TraceSettings

    live = StackRenderer(Stack((Operand(shapes["sphere"]), Operand(shapes["box"], _moved(0.9, 0.0, 0.0))),
                               (Step("union", 1),)))
    camera = _camera(live.frame, "front")
    shaded = live.render(camera, SIZE)
    heat = live.render(camera, SIZE, TraceSettings(mode="iterations"))
    levels = live.render(camera, SIZE, TraceSettings(mode="levels"))
    assert np.array_equal(shaded.hit_mask, heat.hit_mask) and np.array_equal(shaded.hit_mask, levels.hit_mask)
    hit = shaded.hit_mask
    # Levels: each hit is coloured by the level of the leaf it reads, within the operands' levels.
    drawn_levels = np.rint(levels.hit[..., 3][hit]).astype(int)
    assert drawn_levels.min() >= 2 and drawn_levels.max() <= LEVEL
    assert len(np.unique(drawn_levels)) >= 2
    # Shaded by the headlight, so the hue, not the value, is the level's: the brightest pixel of a level has it.
    for level in np.unique(drawn_levels):
        rgb = levels.color[hit][drawn_levels == level, :3].astype(float)
        brightest = rgb[np.argmax(rgb.sum(axis=1))]
        want = np.asarray(level_color(level), dtype=float)[:3]
        assert np.corrcoef(brightest, want * 255)[0, 1] > 0.9 or np.allclose(brightest / brightest.max(),
                                                                             want / want.max(), atol=0.2)
    # Iterations: the heat map of the statistics target's counts, unshaded.
    counts = heat.stats[..., 0][hit].astype(int)
    assert np.array_equal(counts, shaded.stats[..., 0][hit].astype(int))
    expected = np.array([iteration_color(c, 4 * 64) for c in counts[:200]])[:, :3] * 255
    assert np.abs(heat.color[hit][:200, :3].astype(float) - expected).max() <= 2
    live.release()


def test_a_trip_reads_one_operand_and_no_ray_runs_out(shapes):
    """The march reads at most one operand per trip, and calls the field again at the same point while an
    operand it depends on is unread; three needed at once must not evict one another (a ray that did ran into
    the trip cap, drawn as a miss), nor may an operand's value kept across trips, an ulp from its read, flip a
    decision back and forth."""
    require_gl()
    from adf_addon.gl.stack_renderer import StackRenderer

    ops = (Operand(shapes["sphere"]), Operand(shapes["torus"], _moved(0.8, 0.0, 0.2)),
           Operand(shapes["box"], _moved(-0.9, 0.2, -0.3)), Operand(shapes["cylinder"]))
    stacks = [Stack(ops[:2], (Step("union", 1, blend=0.15),)),
              Stack(ops, (Step("union", 1, blend=0.15), Step("union", 2), Step("difference", 3)))]
    for stack in stacks:
        live = StackRenderer(stack)
        for view in ("iso", "front", "top"):
            image = live.render(_camera(live.frame, view), (256, 256))
            assert not (image.status == 3).any(), (len(stack.operands), view)
            seen = image.status > 0
            # probes: one or two fetches per read of a brick pack; reads: at most one per trip
            assert image.stats[..., 1][seen].sum() <= 3 * image.stats[..., 0][seen].sum() * len(stack.operands)
        live.release()


def test_a_sheet_operand_reads_points_and_draws_what_the_single_tracer_draws():
    """An operand with sheet leaves has no leaf solve (its field is not its corners' trilinear): every read is a
    point read, kept only at that point. Its one-operand stack draws the single-ADF tracer's picture."""
    require_gl()
    from adf_addon.gl.renderer import TraceRenderer
    from adf_addon.gl.stack_renderer import StackRenderer
    from benchmarks.sheets import scenes

    disc = build(scenes.tilted_disc(), BuildParams(kind="surface", max_level=LEVEL))
    assert disc.info["sheets"]["sheet_leaves"] > 0
    live = StackRenderer(Stack((Operand(disc),), ()))
    assert "#define STACK_LEAF_SOLVE 0" in dict(live.prog.iface.generated_fragment)["stack operands and steps"]
    assert live.cone is None  # no cone pass: a sheet's field between lattice planes bounds no distance
    single = TraceRenderer(disc, layout="auto")
    for view in ("iso", "front", "top"):
        camera = _camera(live.frame, view)
        image = live.render(camera, SIZE)
        assert not (image.status == 3).any()
        assert _iou(image.hit_mask, single.render(camera, SIZE).hit_mask) >= 0.99
    live.release()


def _tile_cost(image, k=4):
    """Sum over k x k tiles of the longest ray's iterations, times k^2: what a CPU rasteriser pays, which runs a tile
    as long as its slowest pixel (measured on llvmpipe: it tracks the frame time)."""
    it = np.where(image.status > 0, image.stats[..., 0], 0)
    h, w = it.shape
    return float(it[:h // k * k, :w // k * k].reshape(h // k, k, w // k, k).max(axis=(1, 3)).sum() * k * k)


def test_the_cone_pass_starts_rays_nearer_and_changes_no_hit(shapes):
    """One cone per 4 x 4 block (shaders/stack_cone) finds how far all its rays are clear of the surface, and the
    tracer starts them there: the same hits at the same points, and far fewer trips in the tiles."""
    require_gl()
    from adf_addon.gl.stack_renderer import StackRenderer

    ops = (Operand(shapes["sphere"]), Operand(shapes["torus"], _moved(0.8, 0.0, 0.2)),
           Operand(shapes["box"], _moved(-0.9, 0.2, -0.3)), Operand(shapes["cylinder"]))
    stack = Stack(ops, (Step("union", 1, blend=0.15), Step("union", 2), Step("difference", 3)))
    coned, plain = StackRenderer(stack), StackRenderer(stack, cone=False)
    assert coned.cone is not None and plain.cone is None
    for view in ("iso", "front", "top"):
        camera = _camera(coned.frame, view)
        a, b = coned.render(camera, (256, 256)), plain.render(camera, (256, 256))
        assert np.array_equal(a.hit_mask, b.hit_mask), view
        hit = a.hit_mask
        assert np.abs(a.hit[..., :3][hit] - b.hit[..., :3][hit]).max() < 1.0 / (1 << LEVEL), view  # within a cell
        assert _tile_cost(a) < 0.8 * _tile_cost(b), (view, _tile_cost(a), _tile_cost(b))
    coned.release()
    plain.release()


def test_blend_normals_are_the_operands_gradients_through_the_steps(shapes):
    """Where several operands shape the field at a hit (the fillet of a smooth union), its normal is their leaves'
    gradients carried through the steps (stack_gradient: one read each), and agrees with the bake's normals."""
    require_gl()
    from adf_addon.gl.stack_renderer import StackRenderer
    from adf_addon.shading.trace_settings import TraceSettings

    stack = Stack((Operand(shapes["sphere"]), Operand(shapes["torus"], _moved(0.7, 0.0, 0.2))),
                  (Step("union", 1, blend=0.3),))
    live = StackRenderer(stack)
    steps = dict(live.prog.iface.generated_fragment)["stack operands and steps"]
    assert "vec4 stack_gradient(" in steps and "stack_union_d(f, vec4(v[1], g[1])" in steps
    image, baked = _live_and_baked(stack, TraceSettings(mode="normals"))
    both = image.hit_mask & baked.hit_mask
    a = image.color[..., :3][both] / 127.5 - 1.0
    b = baked.color[..., :3][both] / 127.5 - 1.0
    cosine = (a * b).sum(axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    angle = np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))
    assert np.median(angle) < 3.0 and np.percentile(angle, 95) < 10.0, (np.median(angle), np.percentile(angle, 95))
    live.release()
