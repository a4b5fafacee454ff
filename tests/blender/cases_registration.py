"""Registration cases: enable/disable cycles, with ADFs drawn in between, leave nothing behind.

The footprint is counted from Blender's side, not from the add-on's own
tables, so whatever anyone adds to the registration list (new operators,
panels, menus, handlers, properties, timers, GPU caches) is covered without
touching this file:

* classes: every name in ``bpy.types`` and every operator in ``bpy.ops``;
* properties: every RNA property of every ID type (``bpy.props`` pointers);
* app handlers: the length of every list in ``bpy.app.handlers``;
* menus: every ``_draw_funcs`` entry of every Menu/Header/Panel type;
* draw handlers and ``bpy.app.timers``: counted by wrapping
  ``draw_handler_add``/``remove`` of every ``Space`` type and
  ``bpy.app.timers.register``/``unregister`` for the duration of the case
  (Blender lists neither); after the last disable, every handle ever added
  must be gone (removing it again must fail);
* GPU objects: every ``gpu.types`` object reachable from Python (a walk
  from the garbage collector's objects through their referents), plus the
  overlay's texture cache (entries held and alive) and compiled shaders.
"""

from __future__ import annotations

import gc

from case_marks import draws

#: Register/unregister cycles of the cycle case.
CYCLES = 50


class _Counted:
    """Wraps the draw-handler and timer APIs while active, recording what is added and removed."""

    def __init__(self):
        import bpy

        self.handles: list = []  # (space type, handle, region type)
        self.removed: set = set()
        self.timers: list = []
        self._saved: list = []
        #: Where Blender defines the two class methods (``bpy.types.Space``; every space type inherits them).
        self.owners = [t for t in (getattr(bpy.types, n) for n in dir(bpy.types) if n.startswith("Space"))
                       if "draw_handler_add" in vars(t)]

    def __enter__(self):
        import bpy

        for owner in self.owners:
            add, remove = vars(owner)["draw_handler_add"], vars(owner)["draw_handler_remove"]
            self._saved += [(owner, "draw_handler_add", add), (owner, "draw_handler_remove", remove)]
            owner.draw_handler_add = classmethod(self._adder(add))
            owner.draw_handler_remove = classmethod(self._remover(remove))
        timers = bpy.app.timers
        register, unregister = timers.register, timers.unregister
        self._saved += [(timers, "register", register), (timers, "unregister", unregister)]

        def register_timer(fn, *args, **kwargs):
            self.timers.append(fn)
            return register(fn, *args, **kwargs)

        timers.register = register_timer
        return self

    def _adder(self, add):
        def draw_handler_add(cls, *args):
            handle = add.__get__(None, cls)(*args)  # the original, bound to the space type it is called on
            self.handles.append((cls, handle, args[2]))
            return handle
        return draw_handler_add

    def _remover(self, remove):
        def draw_handler_remove(cls, handle, region):
            remove.__get__(None, cls)(handle, region)
            self.removed.add(id(handle))
        return draw_handler_remove

    def __exit__(self, *exc):
        for owner, name, value in reversed(self._saved):
            setattr(owner, name, value)  # the originals: nothing of ours pins bpy at exit (see registration.py)
        self._saved.clear()

    def live_draw_handlers(self) -> int:
        return sum(1 for _space, handle, _region in self.handles if id(handle) not in self.removed)

    def live_timers(self) -> int:
        import bpy

        return sum(1 for fn in set(self.timers) if bpy.app.timers.is_registered(fn))

    def really_removed(self) -> list:
        """Handles Blender still had (removing them again succeeded): should be none."""
        leaked = []
        for space, handle, region in self.handles:
            try:
                space.draw_handler_remove(handle, region)
            except ValueError:
                continue  # already removed: good
            leaked.append((space.__name__, region))
        return leaked


def gpu_objects() -> int:
    """``gpu.types`` objects reachable from Python: a walk from every gc-tracked object through its referents.

    GPU objects are not gc-tracked themselves (and make the dicts holding only
    them untracked too), hence the walk instead of ``gc.get_objects()`` alone.
    """
    import gpu

    kinds = tuple(getattr(gpu.types, n) for n in dir(gpu.types) if n.startswith("GPU") or n == "Buffer")
    gc.collect()
    seen, found = set(), 0
    stack = gc.get_objects()
    while stack:
        obj = stack.pop()
        key = id(obj)
        if key in seen:
            continue
        seen.add(key)
        if isinstance(obj, kinds):
            found += 1
        else:
            stack += gc.get_referents(obj)
    return found


def _menu_funcs() -> int:
    """Functions appended/prepended to menus, headers and panels (``_draw_funcs`` also holds the own ``draw``)."""
    import bpy

    total = 0
    for name in dir(bpy.types):
        draw = getattr(getattr(bpy.types, name, None), "draw", None)
        funcs = getattr(draw, "_draw_funcs", None)
        total += len(funcs) - 1 if funcs else 0
    return total


def _id_properties() -> set:
    """``(ID type, property)`` of every ID type (what ``bpy.props`` pointers on ``bpy.types.Mesh`` etc. add)."""
    import bpy

    out = set()
    for name in dir(bpy.types):
        cls = getattr(bpy.types, name, None)
        if isinstance(cls, type) and issubclass(cls, bpy.types.ID):
            out.update((name, p) for p in cls.bl_rna.properties.keys())
    return out


def footprint(counted: _Counted, full: bool = False, alive: bool = True, package: str = "adf_addon") -> dict:
    """Everything registered in Blender that an add-on can leave behind, as comparable values.

    ``full`` adds the two slow counts (every ``bpy.ops`` operator, 0.2 s; the
    GPU-object walk, 1.7 s); Python-registered operators are in ``bpy.types`` anyway.
    ``alive`` counts the cache entries still referenced anywhere (a garbage collection, 0.1 s).
    ``package``: the add-on's top-level module (``bl_ext.user_default.adf_preview`` once
    installed); its cache and shaders count as empty while it is not imported.
    """
    import sys

    import bpy

    programs = sys.modules.get(f"{package}.blender.overlay.programs")
    cache = sys.modules.get(f"{package}.blender.overlay.cache")
    h = bpy.app.handlers
    out = {
        "types": set(dir(bpy.types)),
        "properties": _id_properties(),
        "app_handlers": {n: len(getattr(h, n)) for n in dir(h) if isinstance(getattr(h, n), list)},
        "menu_funcs": _menu_funcs(),
        "draw_handlers": counted.live_draw_handlers(),
        "timers": counted.live_timers(),
        "texture_cache": len(cache.CACHE) if cache else 0,
        "shaders": len(programs._COMPILED) if programs else 0,
    }
    if alive:
        out["texture_entries_alive"] = cache.CACHE.live_entries() if cache else 0
    if full:
        out["operators"] = {f"{cat}.{op}" for cat in dir(bpy.ops) for op in dir(getattr(bpy.ops, cat))}
        out["gpu_objects"] = gpu_objects()
    return out


def _diff(a: dict, b: dict) -> dict:
    """What differs between two footprints (sets: added/removed members)."""
    out = {}
    for key in a.keys() & b.keys():
        if a[key] != b[key]:
            out[key] = ({"added": sorted(b[key] - a[key])[:20], "removed": sorted(a[key] - b[key])[:20]}
                        if isinstance(a[key], set) else (a[key], b[key]))
    return out


def _draw(obj, cam, view: str):
    """Draw ``obj``'s ADF from ``cam`` into a small offscreen in ``view``; the frame."""
    from overlay_scene import overlay

    obj.adf_display.show = True
    obj.adf_display.view = view
    return overlay([obj], cam, (48, 48))


@draws
def case_register_cycle_50(tmp):
    """50 enable/disable cycles, an ADF drawn (shaded, octree wire) in each: nothing left after any disable."""
    import bpy
    from bpy_helpers import add_monkey, build, fresh_scene
    from overlay_scene import add_camera

    import adf_addon
    from adf_addon.blender import registration
    from adf_addon.shading.blender_info import init_gpu_background

    init_gpu_background()  # gpu usable in background mode (needs the factory scene's camera)
    bpy.ops.wm.read_homefile(use_empty=True)
    with _Counted() as counted:
        before = footprint(counted, full=True)
        assert before["draw_handlers"] == 0 and before["texture_cache"] == 0 and before["shaders"] == 0, before
        fresh_scene()  # registers the add-on
        obj = add_monkey()
        assert build(max_level=3) == {"FINISHED"}  # the ADF stays in the mesh across the cycles
        cam = add_camera((2.6, -5.6, 2.0))
        adf_addon.unregister()
        assert not _diff(before, footprint(counted)), _diff(before, footprint(counted))
        for i in range(CYCLES):
            adf_addon.register()
            view = "OCTREE" if i % 2 else "SHADED"  # both programs, the wire batch every other cycle
            frame = _draw(obj, cam, view)
            assert frame.drawn.sum() > 50, (i, view, int(frame.drawn.sum()))
            on = footprint(counted, full=(i == 1), alive=False)  # the slow counts once (cycle 1: both views drawn)
            assert all(c.is_registered for c in registration.CLASSES), i
            assert on["types"] > before["types"], i  # operators and panels show in bpy.types
            assert on["draw_handlers"] >= 1 and on["texture_cache"] == 1 and on["shaders"] >= 1, (i, on)
            assert on["properties"] > before["properties"], i
            assert sum(on["app_handlers"].values()) > sum(before["app_handlers"].values()), i
            if i == 1:
                assert on["operators"] > before["operators"], i
                assert on["gpu_objects"] > before["gpu_objects"], (i, on["gpu_objects"], before["gpu_objects"])
            assert bpy.ops.object.adf_build.poll()
            adf_addon.unregister()
            off = footprint(counted, full=(i == CYCLES - 1))
            assert not _diff(before, off), (i, _diff(before, off))
            assert not any(c.is_registered for c in registration.CLASSES), i
        assert counted.really_removed() == [], counted.really_removed()
        assert len(counted.handles) >= CYCLES + 1, len(counted.handles)  # the wrapper saw every register
    # Still usable after all that.
    adf_addon.register()
    bpy.ops.mesh.primitive_monkey_add()
    assert bpy.ops.object.adf_build(max_level=3) == {"FINISHED"}
    adf_addon.unregister()
    print(f"REGISTRATION {CYCLES} cycles: before {_summary(before)}; after {_summary(off)}")


def _summary(fp: dict) -> str:
    return ", ".join(f"{k} {len(v) if isinstance(v, (set, dict)) else v}" for k, v in sorted(fp.items())
                     if k != "app_handlers") + f", app handlers {sum(fp['app_handlers'].values())}"


def case_unregister_after_partial_register(tmp):
    """A register that failed half-way can still be unregistered cleanly."""
    import bpy

    import adf_addon
    from adf_addon.blender import registration

    with _Counted() as counted:
        before = footprint(counted)
        bpy.utils.register_class(registration.CLASSES[0])  # as if register() died after one class
        adf_addon.unregister()
        assert not _diff(before, footprint(counted)), _diff(before, footprint(counted))
        adf_addon.register()
        adf_addon.unregister()
        assert not _diff(before, footprint(counted)), _diff(before, footprint(counted))
