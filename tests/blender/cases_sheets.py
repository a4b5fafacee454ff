"""Sheets through the operator and the overlay: a Blender *Plane* with its rotation applied.

An untransformed Plane lies on its cube's centre plane (a lattice plane of
every level), so it shows by luck; after *Apply > Rotation* (0.4, 0.2, 0) it
is off the lattice, and without the sheet shell the overlay draws nothing
(issue 14 measured IoU 0.000). Prints ``SHEETS ...`` lines
(``python tests/blender/run_case.py sheets_rotated_plane``).
"""

from case_marks import draws

SIZE = (384, 384)
EYE = (2.2, -3.4, 2.6)


def _print(*parts):
    print("SHEETS", *parts, flush=True)


def _rotated_plane():
    import bpy
    from bpy_helpers import select_only

    bpy.ops.mesh.primitive_plane_add(size=2.0)
    obj = bpy.context.active_object
    obj.rotation_euler = (0.4, 0.2, 0.0)
    select_only(obj)
    bpy.ops.object.transform_apply(location=False, rotation=True, scale=False)
    assert tuple(obj.rotation_euler) == (0.0, 0.0, 0.0)
    return obj


@draws
def case_sheets_rotated_plane(tmp):
    """Level 8, rotation applied: against Workbench with the default shell IoU >= 0.995 (issue 26), and >= 0.98
    from 3° above its plane; the rim leaves hold its outline (before them: 0.993, and 0.987 at 3° through
    moderngl); stats and panel say so."""
    import bpy
    import numpy as np
    from bpy_helpers import draw_panels, fresh_scene
    from overlay_scene import add_camera, overlay, save_png, workbench_mask

    from adf_addon.blender import store
    from adf_addon.blender.overlay import reference
    from adf_addon.shading.blender_info import init_gpu_background

    init_gpu_background()
    fresh_scene()
    obj = _rotated_plane()
    cam = add_camera(EYE)
    obj.adf_display.show = False
    bpy.context.view_layer.update()
    reference_mask = workbench_mask(cam, SIZE, tmp / "workbench-plane.png")
    assert np.count_nonzero(reference_mask) > 10_000
    grazing = add_camera(_above_plane(obj, 3.0))
    grazing_mask = workbench_mask(grazing, SIZE, tmp / "workbench-plane-3deg.png")
    assert np.count_nonzero(grazing_mask) > 2_000

    scores = {}
    for label, kwargs in (("off", {"sheets": False}), ("default", {"sheets": True, "thickness": 0.0}),
                          ("thickness 0.02", {"sheets": True, "thickness": 0.02})):
        assert bpy.ops.object.adf_build(max_level=8, **kwargs) == {"FINISHED"}, label
        stats = store.read_header(obj.data)["stats"]
        obj.adf_display.show = True
        obj.adf_display.mode = "ALONE"
        frame = overlay([obj], cam, SIZE)
        save_png(tmp / f"overlay-plane-{label.replace(' ', '-')}.png", frame.color)
        scores[label] = reference.iou(reference_mask, frame.drawn)
        sheets = stats.get("sheets")
        _print(f"rotated Plane, level 8, shell {label}: IoU {scores[label]:.4f}"
               f" ({np.count_nonzero(reference_mask)} px); sheets {sheets and sheets['faces']}")
        if label == "off":
            assert sheets is None
        else:
            assert sheets["faces"] == 2 and sheets["parts"] == 1
            lo, hi = np.array(sheets["largest_parts"][0]["bounds"])
            verts = np.array([v.co[:] for v in obj.data.vertices])
            assert np.allclose(lo, verts.min(axis=0), atol=1e-6) and np.allclose(hi, verts.max(axis=0), atol=1e-6)
        if label == "default":
            labels = " ".join(str(c) for c in draw_panels())
            assert "Sheets" in labels and "Shell thickness" in labels and "Sheet leaves" in labels, labels
            assert "Rim leaves" in labels and sheets["rim_leaves"] > 0, labels
            low = overlay([obj], grazing, SIZE)
            save_png(tmp / "overlay-plane-3deg.png", low.color)
            scores["default, 3° above"] = reference.iou(grazing_mask, low.drawn)
            _print(f"rotated Plane, level 8, default shell, 3° above its plane: IoU {scores['default, 3° above']:.4f}"
                   f" ({np.count_nonzero(grazing_mask)} px); {sheets['rim_leaves']} rim leaves")
            scores["without sheet leaves"] = _without_sheet_leaves(obj, cam, reference_mask)
    assert scores["off"] < 0.05, scores  # what issue 14 saw: (nearly) nothing drawn
    assert scores["default"] >= 0.995 and scores["default, 3° above"] >= 0.98, scores
    # The default shell (0.05 cell) exists only through the sheet leaves: the overlay must read their masks.
    assert scores["without sheet leaves"] < 0.9 * scores["default"], scores
    # A thicker shell is still the plane, seen obliquely (0.02 is 2.4 level-8 cells here).
    assert scores["thickness 0.02"] >= 0.95, scores
    _save_reload_keeps_sheet_leaves(obj, cam, tmp)


def _above_plane(obj, degrees: float):
    """A camera position ``degrees`` above the (flat) mesh's plane, 4 units from its centre."""
    import math

    import numpy as np

    verts = np.array([v.co[:] for v in obj.data.vertices])
    centre = verts.mean(axis=0)
    n = np.cross(verts[1] - verts[0], verts[2] - verts[0])
    n /= np.linalg.norm(n)
    n *= 1.0 if n[2] >= 0 else -1.0
    t = np.cross(n, [1.0, 0.0, 0.0])
    t /= np.linalg.norm(t)
    e = math.radians(degrees)
    return tuple(centre + 4.0 * (math.cos(e) * t + math.sin(e) * n))


def _save_reload_keeps_sheet_leaves(obj, cam, tmp):
    """The sheet table lives in the mesh's ID properties: a saved and reopened .blend draws the same pixels."""
    import bpy
    import numpy as np
    from overlay_scene import overlay

    from adf_addon.blender import store

    before_adf = store.load_adf(obj.data)
    before = overlay([obj], cam, SIZE)
    names = obj.name, cam.name
    path = tmp / "sheets.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    obj, cam = (bpy.data.objects[n] for n in names)
    after_adf = store.load_adf(obj.data)
    assert after_adf.sheet_count == before_adf.sheet_count > 0 and after_adf.sheet_half == before_adf.sheet_half
    assert np.array_equal(after_adf.sheet_leaf, before_adf.sheet_leaf)
    assert np.array_equal(after_adf.sheet_mask, before_adf.sheet_mask)
    assert after_adf.rim_count == before_adf.rim_count > 0
    for name in ("rim_leaf", "rim_value", "rim_code"):
        assert np.array_equal(getattr(after_adf, name), getattr(before_adf, name)), name
    after = overlay([obj], cam, SIZE)
    assert np.array_equal(before.drawn, after.drawn)
    _print(f"save and reload: {after_adf.sheet_count} sheet leaves and {after_adf.rim_count} rim leaves kept,"
           " same pixels")


def _without_sheet_leaves(obj, cam, reference_mask):
    """The stored ADF keeps its sheet and rim leaves through the ID properties; the same pack with them
    switched off (``adf_sheet_split = -1``) draws the plain field, whose 0.05-cell shell breaks up."""
    import numpy as np
    from overlay_scene import overlay

    from adf_addon.blender import store
    from adf_addon.blender.overlay import reference
    from adf_addon.blender.overlay.cache import CACHE

    adf = store.load_adf(obj.data)
    assert adf.sheet_count > 0 and adf.sheet_half > 0, "the sheet leaves survive the ID property round trip"
    sp = store.load_pack(obj.data, copy=True)
    codes = sp.textures["adf_sheet_masks"].reshape(-1)[sp.uniforms["adf_sheet_table"]:sp.uniforms["adf_rim_base"]]
    assert sp.uniforms["adf_sheet_split"] >= 0 and np.count_nonzero(codes) == adf.sheet_count + adf.rim_count
    try:
        store.store_pack(obj.data, {"textures": sp.textures, "uniforms": {**sp.uniforms, "adf_sheet_split": -1},
                                    **sp.extra})
        CACHE.clear()
        score = reference.iou(reference_mask, overlay([obj], cam, SIZE).drawn)
    finally:
        store.store_pack(obj.data, {"textures": sp.textures, "uniforms": sp.uniforms, **sp.extra})
        CACHE.clear()
    _print(f"rotated Plane, level 8, default shell without its sheet leaves: IoU {score:.4f}")
    return score
